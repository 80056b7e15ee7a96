"""Fibrobot core: headless vision, calibration, reconstruction and hardware.

Importing this package or any module in it has no side effects and never
imports Qt, pyqtgraph or VTK.
"""

__version__ = "0.1.0"
