"""Decision rules mapping observations to stimuli; installed as ``beetle_sim.controllers``."""
