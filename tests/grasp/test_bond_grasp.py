"""Bond grasp points (SPEC 6.4) on generated bonds' true centerlines."""

from __future__ import annotations

import numpy as np

from fibrobot_core.grasp.bond import BondGraspParams, inspect_bond
from fibrobot_core.sim.dry_scene import random_dry_scene
from fibrobot_core.stereo.compare import _point_to_curve


def _bonds(n_scenes=6):
    for seed in range(n_scenes):
        scene = random_dry_scene(seed, n_bonds=2, n_fibers=0, n_debris=0)
        for b in scene.bonds:
            yield (scene.fibers[b.primary].centerline_um, scene.fibers[b.secondary].centerline_um), b


def test_grasp_points_keep_every_rule_and_lie_on_their_fibers():
    p = BondGraspParams()
    graspable = 0
    for fibers, bond in _bonds():
        d = inspect_bond(fibers, bond.crossing_um)
        if not d.graspable:
            assert d.failed_rule in ("primary_points", "straightness", "secondary_point") and d.tried
            continue
        graspable += 1
        prim, sec = fibers[d.primary], fibers[1 - d.primary]
        centre = np.asarray(bond.crossing_um)[:2]
        assert _point_to_curve(d.primary_points_um, prim).max() < 1.0
        assert _point_to_curve(d.secondary_point_um[None], sec)[0] < 1.0
        assert np.all(np.linalg.norm(d.primary_points_um[:, :2] - centre, axis=1) >= p.d_p_um)
        assert np.linalg.norm(d.secondary_point_um[:2] - centre) >= p.d_s_um
        assert _point_to_curve(d.primary_points_um, sec).min() >= p.d_a_um - 2.0  # sampled every 2 µm
        assert _point_to_curve(d.secondary_point_um[None], prim)[0] >= p.d_a_um - 2.0
        # one primary point each side of the bond
        v = d.primary_points_um[:, :2] - centre
        assert np.dot(v[0], v[1]) < 0
        assert {r.name for r in d.rules} >= {"bond_distance", "other_fiber", "ending", "straightness"}
    assert graspable >= 5


def test_a_short_secondary_is_refused_with_its_reason():
    x = np.linspace(0, 3000, 301)
    primary = np.column_stack([x, np.full_like(x, 1000.0), np.full_like(x, 20.0)])
    y = np.linspace(900, 1200, 31)  # 300 µm: nothing 350 µm from the bond
    secondary = np.column_stack([np.full_like(y, 1500.0), y, np.full_like(y, 45.0)])
    d = inspect_bond((primary, secondary), (1500.0, 1000.0, 40.0))
    assert not d.graspable and d.failed_rule in ("secondary_point", "primary_points")
