"""Bonds: split into two fibers in each view, paired between views, reconstructed."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.calibration import project
from fibrobot_core.errors import BadInputError
from fibrobot_core.stereo.bond import reconstruct_bond, split_bond
from fibrobot_core.stereo.compare import compare_curves
from tests.stereo.sim_views import simulated_views


@pytest.fixture(scope="module")
def bond_views():
    from fibrobot_core.sim.dry_scene import random_dry_scene

    scene = random_dry_scene(5, n_bonds=3, n_fibers=2, n_debris=2)
    Ps, results, _axis = simulated_views(scene, seed=5, mode="bond")
    return scene, Ps, results


def _bond_objects(Ps, results, bond):
    out = []
    for P, r in zip(Ps, results):
        c = project(P, np.array([bond.crossing_um]))[0]
        out.append(min((o for o in r.objects if o.object_class == "bond"),
                       key=lambda o: np.linalg.norm(np.asarray(o.branch_points_px).mean(axis=0) - c)))
    return out


def test_split_gives_two_fibers_through_the_bond(bond_views):
    scene, Ps, results = bond_views
    bond = scene.bonds[0]
    obj = _bond_objects(Ps, results, bond)[0]
    split = split_bond(obj)
    ends = {tuple(e) for e in obj.end_points_px.tolist()}
    assert {tuple(f[0]) for f in split.fibers_px} | {tuple(f[-1]) for f in split.fibers_px} == ends
    angles = np.array(split.arm_angles_deg)
    assert np.all(np.diff(angles) > 0)  # sorted clockwise
    for f in split.fibers_px:  # each passes by the bond centre
        assert np.min(np.linalg.norm(f - split.centre_px, axis=1)) < 3.0


def test_every_generated_bond_is_reconstructed_as_its_two_fibers(bond_views):
    scene, Ps, results = bond_views
    for bond in scene.bonds:
        rec = reconstruct_bond(Ps[0], Ps[1], *_bond_objects(Ps, results, bond))
        truths = [scene.fibers[bond.primary].centerline_um, scene.fibers[bond.secondary].centerline_um]
        for fiber in rec.fibers:
            best = min((compare_curves(fiber.centerline_um, t) for t in truths), key=lambda c: c.mean_um)
            assert best.coverage >= 0.9 and best.mean_um <= 10.0
        assert np.hypot(*(rec.bond_point_um - bond.crossing_um)[:2]) < 15.0


def test_a_fiber_is_not_split_as_a_bond(bond_views):
    _scene, _Ps, results = bond_views
    fiber = next(o for o in results[0].objects if o.object_class == "fiber")
    with pytest.raises(BadInputError, match="not a bond"):
        split_bond(fiber)
