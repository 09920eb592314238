"""Data the simulator loads: MJCF exports, reference tables, fitted parameters (see README.md)."""
