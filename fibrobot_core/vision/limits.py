"""Plausible ranges of inputs, shared by the CLI and the pipeline."""

#: the pixel sizes a microscope frame can have (µm); outside them a typo is likelier
MIN_UM_PER_PX = 0.01
MAX_UM_PER_PX = 1000.0

#: the largest image read (width x height), checked in the file's header before decoding:
#: 100 Mpx is 10 000 x 10 000, several times the largest microscope camera (a 16-bit
#: frame of it is 200 MB); a file declaring more is refused, naming its size and this limit
MAX_IMAGE_PIXELS = 100_000_000
