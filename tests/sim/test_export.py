"""fibrobot sim-scene: each view and a ground truth whose matrices are the real ones."""

from __future__ import annotations

import json

import cv2
import numpy as np

from fibrobot_core.cli import main
from fibrobot_core.sim.scene_truth import scene_from_dict


def test_sim_scene_writes_views_and_truth_that_match(tmp_path, capsys):
    assert main(["sim-scene", "--out", str(tmp_path), "--seed", "3", "--zoom", "2"]) == 0
    assert "2 bonds" in capsys.readouterr().out
    doc = json.loads((tmp_path / "truth.json").read_text(encoding="utf-8"))
    scene = scene_from_dict(doc)
    assert doc["seed"] == 3 and abs(doc["capture"]["um_per_px"] - 18970 * 0.58 / 2 / 2452) < 1e-3
    for view in doc["capture"]["views"]:
        image = cv2.imread(str(tmp_path / view["image"]), cv2.IMREAD_UNCHANGED)
        assert image.shape == (2056, 2452)
        if image.dtype == np.uint16:  # the built-in Fibrobot II's cameras are Mono12: 12-bit data as it came
            assert image.max() <= 4095
            image = image * (255.0 / 4095.0)
        P = np.asarray(view["P_stage"])
        for fiber in scene.fibers:  # the stage is at its zero pose, so the scene is where the truth says
            pts = np.column_stack([fiber.centerline_um, np.ones(len(fiber.centerline_um))]) @ P.T
            uv = np.round(pts[:, :2] / pts[:, 2:]).astype(int)
            inside = (uv[:, 0] >= 0) & (uv[:, 0] < 2452) & (uv[:, 1] >= 0) & (uv[:, 1] < 2056)
            grey = image[uv[inside, 1], uv[inside, 0]]
            assert np.median(grey) > 30  # the projected centerline runs along the bright fiber
        background = np.median(image)
        assert background < 20


def test_sim_scene_with_fibrobot1_gives_one_top_view(tmp_path, capsys):
    from pathlib import Path

    rig = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs" / "fibrobot1_sim.toml"
    assert main(["sim-scene", "--out", str(tmp_path), "--rig", str(rig), "--zoom", "1"]) == 0
    doc = json.loads((tmp_path / "truth.json").read_text(encoding="utf-8"))
    assert [v["image"] for v in doc["capture"]["views"]] == ["view1.png"] and doc["capture"]["layout"] == "top"
    assert doc["bonds"] == [] and doc["debris"] == []
