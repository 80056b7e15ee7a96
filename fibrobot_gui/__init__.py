"""Fibrobot operator application (PySide6 + pyqtgraph + VTK).

Adapts the Qt-free core to Qt; nothing in :mod:`fibrobot_core` imports this.
"""
