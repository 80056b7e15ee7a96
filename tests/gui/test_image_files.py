"""The application's screenshots are written like every result file: atomically, any name."""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image
from PySide6.QtGui import QColor, QImage

from fibrobot_gui.image_files import save_png


def _picture():
    image = QImage(40, 30, QImage.Format.Format_RGB888)
    image.fill(QColor(10, 200, 30))
    return image


def test_a_screenshot_goes_to_a_folder_not_named_in_utf8(tmp_path):
    folder = tmp_path / os.fsdecode(b"caf\xe9")
    path = save_png(_picture(), folder / "shot.png")
    assert os.listdir(os.fsencode(folder)) == [b"shot.png"]
    pixels = np.asarray(Image.open(path))
    assert pixels.shape == (30, 40, 3) and tuple(pixels[0, 0]) == (10, 200, 30)


def test_a_screenshot_that_cannot_be_saved_raises_and_leaves_nothing(tmp_path):
    with pytest.raises(OSError):
        save_png(_picture(), tmp_path)  # a folder
    with pytest.raises(OSError, match="cannot encode"):
        save_png(QImage(), tmp_path / "null.png")
    assert list(tmp_path.iterdir()) == []
