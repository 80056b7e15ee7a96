"""Dry samples: bonds crossing at 40-90 degrees, debris, exported ground truth."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fibrobot_core.analysis import analyze_image
from fibrobot_core.errors import BadInputError
from fibrobot_core.sim.dry_scene import random_dry_scene
from fibrobot_core.sim.render import render_top_view
from fibrobot_core.sim.scene_truth import load_scene_truth, save_scene_truth
from fibrobot_core.sim.stage import scene_on_stage


@pytest.mark.parametrize("seed", range(4))
def test_bonds_cross_once_with_the_secondary_on_top(seed):
    scene = random_dry_scene(seed, n_bonds=3, n_fibers=2, n_debris=4)
    assert len(scene.bonds) == 3 and len(scene.fibers) == 8 and len(scene.debris) == 4
    for bond in scene.bonds:
        assert 40.0 - 1e-6 <= bond.angle_deg <= 90.0 + 1e-6
        p, s = scene.fibers[bond.primary], scene.fibers[bond.secondary]
        c = np.asarray(bond.crossing_um)
        i1 = int(np.argmin(np.linalg.norm(p.centerline_um[:, :2] - c[:2], axis=1)))
        i2 = int(np.argmin(np.linalg.norm(s.centerline_um[:, :2] - c[:2], axis=1)))
        # the contact is the primary's top and the secondary's bottom
        assert c[2] == pytest.approx(p.centerline_um[i1, 2] + p.width_um / 2)
        assert s.centerline_um[i2, 2] - s.width_um / 2 == pytest.approx(c[2], abs=1.0)
        # nothing rests below the glass
        assert (p.centerline_um[:, 2] >= p.width_um / 2 - 1e-9).all()
        assert (s.centerline_um[:, 2] >= s.width_um / 2 - 1e-9).all()


def test_separate_objects_keep_their_gap():
    scene = random_dry_scene(5, gap_um=120.0)
    bonded = {i for b in scene.bonds for i in (b.primary, b.secondary)}
    groups = [[b.primary, b.secondary] for b in scene.bonds] + [[i] for i in range(len(scene.fibers))
                                                                  if i not in bonded]
    clouds = [(np.vstack([scene.fibers[i].centerline_um[:, :2] for i in g]),
               max(scene.fibers[i].width_um for i in g) / 2) for g in groups]
    for a in range(len(clouds)):
        for b in range(a + 1, len(clouds)):
            d = cKDTree(clouds[a][0]).query(clouds[b][0], k=1)[0].min()
            assert d >= 120.0 + clouds[a][1] + clouds[b][1] - 1e-6


def test_analysis_finds_the_bonds_and_fibers_and_sets_debris_aside():
    scene = random_dry_scene(1)
    image, _ = render_top_view(scene, um_per_px=2.0)
    classes = Counter(o.object_class for o in analyze_image(image, um_per_px=2.0, mode="dry-fiber").objects)
    n_separate = len(scene.fibers) - 2 * len(scene.bonds)
    assert classes == {"fiber": n_separate, "bond": len(scene.bonds)}


def test_ground_truth_round_trips_exactly(tmp_path):
    scene = random_dry_scene(7)
    path = save_scene_truth(scene, tmp_path / "truth.json", seed=7, kind="dry")
    data = json.loads(path.read_text(encoding="utf-8"))
    assert data["seed"] == 7 and data["schema_version"] == 1 and len(data["bonds"]) == 2
    back = load_scene_truth(path)
    assert back.bonds == scene.bonds and back.debris == scene.debris and back.field_um == scene.field_um
    for a, b in zip(back.fibers, scene.fibers):
        assert np.array_equal(a.centerline_um, b.centerline_um) and np.array_equal(a.brightness, b.brightness)


@pytest.mark.parametrize("text, message", [
    ("{", "not valid JSON"),
    ('{"fibers": []}', "not a Fibrobot scene truth file"),
    ('{"schema_version": 1, "fibers": [{"width_um": 3}]}', "malformed scene truth"),
    ('{"schema_version": 1, "field_um": [1, 1], "fibers": [], '
     '"bonds": [{"primary": 0, "secondary": 1, "crossing_um": [0, 0, 0], "angle_deg": 50}]}', "bond refers to fiber"),
])
def test_bad_truth_files_are_named(tmp_path, text, message):
    path = tmp_path / "t.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(BadInputError, match=message):
        load_scene_truth(path)


def test_stage_moves_bonds_and_debris_with_the_fibers():
    scene = random_dry_scene(2)
    moved = scene_on_stage(scene, angle_deg=90.0, xy_um=(100.0, 0.0), axis_um=(0.0, 0.0))
    x, y, z = scene.bonds[0].crossing_um
    assert moved.bonds[0].crossing_um == pytest.approx((-y + 100.0, x, z))
    x, y, z = scene.debris[0].centre_um
    assert moved.debris[0].centre_um == pytest.approx((-y + 100.0, x, z))
    assert moved.debris[0].heading_deg == pytest.approx(scene.debris[0].heading_deg + 90.0)
