"""Stereo curve reconstruction: exact and noisy synthetic views (Fabbri &
Kimia's curves), the simulated rig's tilted views, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.errors import BadInputError
from fibrobot_core.stereo import reconstruct_curve
from fibrobot_core.stereo.compare import compare_curves
from tests.stereo.sim_views import simulated_views, true_fiber_paths
from tests.stereo.synthcurves import load_synthcurves


@pytest.fixture(scope="module")
def synth(shared_data):
    curves, Ps, proj = load_synthcurves(shared_data, (0, 1))
    long = [i for i, c in enumerate(curves) if len(c) >= 80]
    return curves, Ps, proj, long


def test_exact_projections_give_the_exact_curve(synth):
    curves, Ps, proj, long = synth
    for i in long[:8]:
        r = reconstruct_curve(Ps[0], Ps[1], proj[0][i], proj[1][i], method="epipolar", max_step_um=0.5)
        c = compare_curves(r.centerline_um, curves[i], cover_um=0.5)
        assert c.mean_um < 0.01 and c.coverage > 0.97, i


def test_noisy_views_error_is_sub_pixel_and_the_uncertainty_honest(synth):
    curves, Ps, proj, long = synth
    rng = np.random.default_rng(1)
    means, within, refused = [], [], 0
    for i in long:
        p1 = proj[0][i] + rng.normal(0, 0.5, proj[0][i].shape)
        p2 = proj[1][i] + rng.normal(0, 0.5, proj[1][i].shape)
        try:
            r = reconstruct_curve(Ps[0], Ps[1], p1, p2, method="epipolar", max_step_um=0.5)
        except BadInputError:
            refused += 1  # said so, rather than a wrong curve
            continue
        c = compare_curves(r.centerline_um, curves[i])
        means.append(c.mean_um)
        within.append(np.mean(c.distances_um <= 3 * r.uncertainty_um))
    assert refused <= 0.1 * len(long)
    assert np.median(means) < 0.43  # one pixel is 0.43 scene units here
    assert np.median(within) > 0.9


def test_reversed_second_path_is_oriented(synth):
    curves, Ps, proj, long = synth
    i = long[0]
    a = reconstruct_curve(Ps[0], Ps[1], proj[0][i], proj[1][i])
    b = reconstruct_curve(Ps[0], Ps[1], proj[0][i], proj[1][i][::-1])
    assert np.allclose(a.centerline_um, b.centerline_um, atol=1e-6)


@pytest.fixture(scope="module")
def rig_views():
    from fibrobot_core.sim.dry_scene import random_dry_scene

    scene = random_dry_scene(3, n_bonds=0, n_fibers=8, n_debris=0)
    Ps, results, _axis = simulated_views(scene, seed=3, mode="dry-fiber")
    pairs = [(f, paths) for f in scene.fibers if (paths := true_fiber_paths(Ps, results, f.centerline_um))]
    return Ps, pairs


def test_simulated_rig_fibers_meet_the_accuracy_figures(rig_views):
    Ps, pairs = rig_views
    assert len(pairs) >= 6
    good = 0
    for fiber, (p1, p2) in pairs:
        r = reconstruct_curve(Ps[0], Ps[1], p1, p2)
        steps = np.linalg.norm(np.diff(r.centerline_um, axis=0), axis=1)
        assert steps.max() <= 10.0 + 1e-9 and len(r.uncertainty_um) == len(r.centerline_um)
        if r.reason is not None:  # a fiber along the epipolar direction is flagged, not presented as good
            assert "rotate the stage" in r.reason and r.ambiguous_share > 0.05
            continue
        good += 1
        assert r.method == "epipolar"
        c = compare_curves(r.centerline_um, fiber.centerline_um)
        assert c.mean_um <= 10.0 and c.max_um <= 30.0 and c.coverage >= 0.95
    assert good >= len(pairs) // 2


def test_the_thesis_method_runs_side_by_side(rig_views):
    Ps, pairs = rig_views
    fiber, (p1, p2) = pairs[0]
    r = reconstruct_curve(Ps[0], Ps[1], p1, p2, method="curvature")
    assert r.method == "curvature" and len(r.correspondences) > 50
    assert compare_curves(r.centerline_um, fiber.centerline_um).mean_um < 60.0


def test_paths_of_different_fibers_are_not_presented_as_good(rig_views):
    Ps, pairs = rig_views
    (_f1, (p1, _)), (_f2, (_, q2)) = pairs[0], pairs[1]
    try:
        r = reconstruct_curve(Ps[0], Ps[1], p1, q2)
    except BadInputError as exc:
        assert "do not correspond" in str(exc)
    else:
        assert r.reason is not None


@pytest.mark.parametrize("path, message", [
    (np.zeros((1, 2)), "N >= 2"), (np.zeros((5, 3)), r"\(N, 2\)"), (np.full((5, 2), np.nan), "NaN"),
])
def test_bad_paths_are_named(path, message):
    P = np.hstack([np.eye(3), np.zeros((3, 1))])
    with pytest.raises(BadInputError, match=message):
        reconstruct_curve(P, P, path, np.zeros((5, 2)))
