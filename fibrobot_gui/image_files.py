"""Pictures the application saves (screenshots) go to disk like every other
result file: encoded in memory, then written atomically by
:func:`fibrobot_core.files.write_bytes_atomically` (a name that is not UTF-8
included; Qt's own ``save(path)`` neither writes atomically nor takes one)."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QBuffer, QByteArray, QIODevice

from fibrobot_core.files import write_bytes_atomically


def save_png(picture, path: str | Path) -> Path:
    """``picture`` (a QPixmap or QImage) as a PNG file at ``path``; :class:`OSError` when it cannot be."""
    data = QByteArray()
    buffer = QBuffer(data)
    buffer.open(QIODevice.OpenModeFlag.WriteOnly)
    if picture.isNull() or not picture.save(buffer, "PNG"):
        raise OSError(f"cannot encode the picture for {path} as PNG")
    buffer.close()
    return write_bytes_atomically(path, bytes(data))
