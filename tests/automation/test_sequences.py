"""The three sequences on the simulated rig, unattended: a fiber comes up, a bond breaks."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.automation.sequence import BOND_STEPS, FIBER_STEPS
from fibrobot_core.errors import BadInputError


def _tips_above_glass(auto, names):
    out = {}
    for g in names:
        f = auto.frames[g]
        out[g] = auto.bench.rig.manipulators[g].position_um()[2] + f.marker_to_tip_um[2] - f.glass_z_um
    return out


@pytest.mark.parametrize("rig", ["wet_rig", "dry_rig"])
def test_a_fiber_is_lifted_and_taken_away(rig, request):
    auto = request.getfixturevalue(rig)
    auto.new_sample(301)
    sim = auto.bench.simulation
    before = len(sim.handling.visible_scene().fibers)
    result = auto.cycle(301)
    assert result.outcome == "success", result.cause
    assert [s for s, _t in result.steps] == list(FIBER_STEPS)
    assert len(sim.handling.visible_scene().fibers) == before - 1  # it came up and went with the grippers
    assert [j["holds"] for j in result.judge] == [True, True]  # both jaws held, as the simulated judge says
    assert set(result.grasp_points_um) == {"N", "S"}
    assert 0 < result.compute_s < result.cycle_s
    # back at the ready positions, above the safe height, nothing below the glass
    assert all(h >= auto.params.safe_height_um - 1 for h in _tips_above_glass(auto, ("N", "S")).values())
    t = result.target
    assert t["length_um"] > 500 and 10 < t["width_um"] < 80 and len(t["centerline_um"]) > 10


def test_a_bond_is_grasped_by_three_and_pulled_apart(bond_rig):
    auto = bond_rig
    auto.new_sample(105)
    result = auto.cycle(105)
    assert result.outcome == "success", result.cause
    assert [s for s, _t in result.steps] == list(BOND_STEPS)
    assert set(result.grasp_points_um) == {"N", "S", "W"}
    assert [j["holds"] for j in result.judge] == [True, True, True]
    sim = auto.bench.simulation
    assert len(sim.handling.log.breaks) == 1  # it broke at its own shear strength
    assert result.break_force_mN is None and result.test is None  # nothing measured it: no force is reported
    assert len(sim.handling.visible_scene().bonds) == len(sim.scene.bonds) - 1


def test_a_grasp_that_misses_is_seen_to_fail_with_the_judges_reason(wet_rig):
    """The jaw bottom commanded 60 µm above the glass (the judge allows 0-40):
    the fiber stays, re-imaging sees it there, and the cause names the rule."""
    from dataclasses import replace

    auto = wet_rig
    auto.params = replace(auto.params, jaw_bottom_min_um=60.0, jaw_bottom_max_um=60.0)
    auto.new_sample(302)
    sim = auto.bench.simulation
    before = len(sim.handling.visible_scene().fibers)
    result = auto.cycle(302)
    assert result.outcome == "failure"
    assert "did not come up" in result.cause and "height" in result.cause
    assert len(sim.handling.visible_scene().fibers) == before


def test_nothing_graspable_is_said_and_nothing_moves(wet_rig):
    from fibrobot_core.sim.scene import FiberModel, FiberScene

    auto = wet_rig
    sim = auto.bench.simulation
    short = FiberModel(centerline_um=np.array([[1900.0, 1700.0, 10.0], [2100.0, 1700.0, 10.0]]), width_um=20.0,
                       brightness=np.array([120.0, 120.0]))
    sim.load_scene(FiberScene(fibers=(short,), field_um=sim.scene.field_um))
    before = auto.bench.rig.positions()
    result = auto.cycle(None)
    assert result.outcome == "nothing" and "no graspable target" in result.cause
    after = auto.bench.rig.positions()
    assert all(abs(after[k] - before[k]) < 1e-3 for k in before)


def test_a_cycle_is_refused_at_another_zoom_than_the_calibrations(wet_rig):
    """An operator zoomed in to look closer: every pixel-to-µm mapping would be wrong."""
    optics = wet_rig.bench.rig.optics
    start = {m: wet_rig.bench.rig.manipulators[m].position_um() for m in ("N", "S")}
    optics.set_zoom(3.0)
    wet_rig.bench.simulation._optics_settle()
    with pytest.raises(BadInputError, match=r"zoom 3\.00 but the calibrations are for zoom 2.*calibrate at 3\.00"):
        wet_rig.cycle(1)
    assert {m: wet_rig.bench.rig.manipulators[m].position_um() for m in ("N", "S")} == start  # nothing moved
    optics.set_zoom(2.0)
    wet_rig.bench.simulation._optics_settle()
    assert wet_rig.refuse_cycle() is None  # back at the calibrated zoom: cycles run again
