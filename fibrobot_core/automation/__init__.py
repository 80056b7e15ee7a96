"""Automated grasp sequences, their safety checks, the run folder and the measurement record (no Qt)."""
