"""Plausible ranges of inputs, shared by the CLI and the pipeline."""

#: the pixel sizes a microscope frame can have (µm); outside them a typo is likelier
MIN_UM_PER_PX = 0.01
MAX_UM_PER_PX = 1000.0
