"""Simulation: generated fiber scenes with ground truth, and (later) the simulated rig."""
