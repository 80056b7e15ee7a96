"""The grasp judge names the first condition a commanded grasp fails."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.sim.grasp_judge import GraspCommand, judge_grasp
from fibrobot_core.sim.scene import FiberModel, FiberScene


def straight(y: float, z: float = 15.0, x0: float = 0.0, x1: float = 1000.0) -> FiberModel:
    x = np.linspace(x0, x1, 251)
    return FiberModel(np.column_stack([x, np.full_like(x, y), np.full_like(x, z)]), 30.0, np.full(251, 150.0))


SCENE = FiberScene((straight(0.0), straight(600.0)), (1000.0, 1000.0))


def cmd(**kw):
    base = dict(point_um=(500.0, 10.0), closing_deg=90.0, opening_um=200.0, jaw_bottom_um=10.0)
    base.update(kw)
    return GraspCommand(**base)


def test_a_good_grasp_holds():
    v = judge_grasp(SCENE, cmd())
    assert v.holds and v.failed is None and v.fiber == 0
    assert v.measured["lateral_um"] == pytest.approx(10.0)


@pytest.mark.parametrize("change, failed", [
    (dict(point_um=(500.0, 90.0)), "lateral"),  # 90 µm off with a 200 µm opening: beyond 40%
    (dict(jaw_bottom_um=60.0), "height"),  # jaw bottom too high above the glass
    (dict(closing_deg=20.0), "angle"),  # closing almost along the fiber
    (dict(point_um=(40.0, 0.0)), "ending"),  # only 40 µm of fiber beyond the point
])
def test_failures_are_named(change, failed):
    v = judge_grasp(SCENE, cmd(**change))
    assert not v.holds and v.failed == failed


def test_another_fiber_between_the_jaws():
    crossing = FiberModel(np.column_stack([np.full(101, 520.0), np.linspace(-200, 200, 101), np.full(101, 15.0)]),
                          30.0, np.full(101, 150.0))
    v = judge_grasp(FiberScene((straight(0.0), crossing), (1000.0, 1000.0)), cmd())
    assert v.failed == "other_fiber"


def test_judge_follows_the_profiles_gripper():
    from pathlib import Path

    from fibrobot_core.hardware.profile import load_profile
    from fibrobot_core.sim.grasp_judge import JudgeParams

    rigs = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs"
    one = JudgeParams.for_gripper(load_profile(rigs / "fibrobot1_sim.toml").gripper)
    two = JudgeParams.for_gripper(load_profile(rigs / "fibrobot2_sim.toml").gripper)
    assert (one.jaw_height_um, one.jaw_length_um) == (100.0, 100.0)  # SG-06-EX, 100 µm tips
    assert (two.jaw_height_um, two.jaw_length_um) == (250.0, 200.0)  # SG-1730-M, SPEC 8's 200 µm section
