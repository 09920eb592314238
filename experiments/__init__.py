"""Protocols, measurements and the ``beetle-sim`` command line; installed as ``beetle_sim.experiments``."""
