"""Alignment by the rotary stage and the hand-off into each gripper's frame (SPEC 6.5)."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.calibration.rotary_axis import RotaryAxis, rotate_about_axis
from fibrobot_core.grasp.alignment import (
    align_bond,
    align_fiber,
    alignment_angle_deg,
    assign_fiber_grippers,
    hand_off,
)

AXIS = RotaryAxis(centre_um=(2000.0, 1700.0, 0.0), direction=(0.0, 0.0, 1.0), radius_um=0.0, rms_um=0.0,
                  angles_deg=())


@pytest.mark.parametrize("direction_deg, expected", [(0.0, 90.0), (90.0, 0.0), (30.0, 60.0), (120.0, -30.0),
                                                     (-45.0, -45.0)])
def test_the_smallest_turn_puts_the_line_along_y(direction_deg, expected):
    a = np.radians(direction_deg)
    assert alignment_angle_deg((0, 0, 0), (np.cos(a), np.sin(a), 0)) == pytest.approx(expected)


def test_aligned_fiber_runs_along_y_and_n_takes_the_northern_point():
    pts = np.array([[1500.0, 1600.0, 30.0], [2300.0, 2100.0, 80.0]])
    al = align_fiber(pts, AXIS)
    d = al.points_after_um[1] - al.points_after_um[0]
    assert abs(d[0]) < 1e-9 and abs(al.angle_deg) <= 90.0
    assert np.linalg.norm(d) == pytest.approx(np.linalg.norm(pts[1] - pts[0]))  # a rigid turn
    grippers = assign_fiber_grippers(al.points_after_um)
    assert grippers["N"][1] < grippers["S"][1]


def test_bond_turns_the_long_way_when_the_secondary_would_land_east():
    primary = np.array([[2000.0, 1000.0, 40.0], [2000.0, 2400.0, 40.0]])  # already along y
    bond = np.array([2000.0, 1700.0, 60.0])
    east = np.array([2400.0, 1700.0, 40.0])
    al = align_bond(primary, east, bond, AXIS)
    assert al.supplementary and abs(abs(al.angle_deg) - 180.0) < 1e-9
    assert al.points_after_um[2, 0] < bond[0]  # now west of the bond, where W reaches
    west = np.array([1600.0, 1700.0, 40.0])
    assert not align_bond(primary, west, bond, AXIS).supplementary


def test_rotation_about_the_axis_matches_the_simulated_stage():
    from fibrobot_core.sim.stage import stage_transform

    pts = np.array([[1200.0, 900.0, 20.0], [2600.0, 2500.0, 70.0]])
    moved = stage_transform(pts, angle_deg=37.0, axis_um=(2000.0, 1700.0))
    assert np.allclose(rotate_about_axis(pts, AXIS.centre_um, AXIS.direction, 37.0), moved)


@pytest.mark.slow  # ~6 s
def test_hand_off_puts_each_jaw_tip_on_the_point():
    """End to end on the simulated rig: calibrate N and S, take a point in
    N's frame, command both to it, and look where their tips really are."""
    from fibrobot_core.calibration.run import CalibrationRun, CalibrationSettings
    from fibrobot_core.calibration.store import calibration_document, calibration_from_document
    from fibrobot_core.sim.mounts import MOUNTS
    from fibrobot_core.station.bench import open_bench

    settings = CalibrationSettings(grid=(4, 4, 3), validation=(2, 2, 2), rotary_angles_deg=(-5.0, 0.0, 5.0, 10.0))
    bench = open_bench(zoom=2.0, seed=6)
    try:
        sim = bench.simulation
        cals = {}
        for name in ("N", "S"):
            cal = CalibrationRun(bench, name, settings, centre_um=sim.calibration_start(name)).run()
            cals[name] = calibration_from_document(calibration_document(cal, profile=bench.profile))
        target_stage = np.array([2050.0, 1650.0, 40.0])
        in_n = MOUNTS["N"].from_stage(target_stage)
        commands = hand_off({"N": in_n, "S": in_n}, "N", cals)
        for name, position in commands.items():
            for status in bench.rig.manipulators[name].move_to_um(tuple(position)):
                status.wait()
            assert np.linalg.norm(sim.tip_um(name) - target_stage) < 8.0, name
    finally:
        bench.close()
