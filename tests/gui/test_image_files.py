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


def test_the_windows_results_csv_and_screenshot_go_through_the_atomic_writer(tmp_path, qapp):
    from types import SimpleNamespace

    from PySide6.QtGui import QPixmap

    from fibrobot_gui.image_files import save_png
    from fibrobot_gui.widgets.results_panel import ResultsPanel

    result = SimpleNamespace(target={"kind": "fiber", "length_um": 1200.0, "width_um": 30.0}, outcome="success",
                             cause=None, cycle_s=9.5, compute_s=0.41, overrides=[])
    pixmap = QPixmap(20, 10)
    pixmap.fill(QColor(1, 2, 3))
    panel = ResultsPanel()
    panel.add(1, result)
    folder = tmp_path / os.fsdecode(b"caf\xe9")
    assert panel.export_csv(str(folder / "results.csv")) == 1
    assert (folder / "results.csv").read_text().splitlines()[1].startswith("1,fiber,success,,1200.0,30.0")
    save_png(pixmap, str(folder / "shot.png"))
    assert Image.open(folder / "shot.png").size == (20, 10)
    with pytest.raises(OSError):  # a folder: refused, nothing half-written
        panel.export_csv(str(tmp_path))
    assert sorted(os.listdir(os.fsencode(folder))) == [b"results.csv", b"shot.png"]
