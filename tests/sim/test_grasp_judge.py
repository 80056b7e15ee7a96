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
