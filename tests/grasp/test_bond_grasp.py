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


def _cross(secondary_half_um: float = 700.0):
    """A straight primary along x and a straight secondary across it at x = 1500: the secondary's
    only valid points lie 500-600 µm from the primary (d_a 500, d_e 100), either side."""
    x = np.linspace(0, 3000, 601)
    primary = np.column_stack([x, np.full_like(x, 1000.0), np.full_like(x, 20.0)])
    y = np.linspace(1000 - secondary_half_um, 1000 + secondary_half_um, 281)
    secondary = np.column_stack([np.full_like(y, 1500.0), y, np.full_like(y, 45.0)])
    return (primary, secondary), (1500.0, 1000.0, 40.0)


def _particles(*centres_xy):
    pts = np.asarray(centres_xy, dtype=float)
    return lambda q: float(np.min(np.linalg.norm(pts - np.asarray(q, dtype=float)[:2], axis=1)))


def test_a_bond_is_refused_for_a_particle_within_its_jaw_clearance():
    fibers, centre = _cross()
    free = inspect_bond(fibers, centre)
    assert free.graspable
    rules = {r.name: r for r in free.rules}
    assert rules["clearance"].threshold == BondGraspParams().jaw_clearance_um
    # a particle beside each stretch of the secondary where W could close: nowhere is clear
    crowded = inspect_bond(fibers, centre, clearance_at=_particles((1560.0, 450.0), (1560.0, 1550.0)))
    assert not crowded.graspable and crowded.failed_rule == "clearance"
    assert any("within 150 µm" in t for t in crowded.tried)
    # the same particles outside a smaller clearance leave it graspable, W at least that far from them
    small = inspect_bond(fibers, centre, BondGraspParams(jaw_clearance_um=50.0),
                         clearance_at=_particles((1560.0, 450.0), (1560.0, 1550.0)))
    assert small.graspable
    assert {r.name: r for r in small.rules}["clearance"].value >= 50.0


def test_a_particle_beside_a_chosen_point_moves_it_out_of_the_clearance():
    fibers, centre = _cross()
    free = inspect_bond(fibers, centre)
    n_point = free.primary_points_um[0]
    near = _particles(n_point[:2] + np.array([0.0, 60.0]))
    moved = inspect_bond(fibers, centre, clearance_at=near)
    assert moved.graspable
    for p in list(moved.primary_points_um) + [moved.secondary_point_um]:
        assert near(p) >= BondGraspParams().jaw_clearance_um
    assert np.linalg.norm(moved.primary_points_um[0] - n_point) > 50.0
