"""Sample modes: wet fiber (one camera, 2D), dry fiber and bond (two views, 3D)."""

MODES = ("wet", "dry-fiber", "bond")
