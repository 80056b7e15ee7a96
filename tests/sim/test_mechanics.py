"""The simulated sample's mechanics on hand-made geometry: springs in series, a bond that breaks at
its shear strength, a fiber at its weakest place or at a squeezing jaw, a jaw that slides past its
friction limit, and a clamped beam under a probe."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.sim.mechanics import (
    FiberMaterial,
    Mechanics,
    MechanicsParams,
    Seating,
    jaw_hold_uN,
    strength_at_jaw,
)

WELL_SEATED = Seating(lateral_um=0.0, opening_um=100.0, angle_deg=0.0, straightness=1.0, squeeze_um=1.0)


def straight(length_um=2000.0, n=201):
    x = np.linspace(0.0, length_um, n)
    return np.column_stack([x, np.zeros(n), np.full(n, 10.0)])


def material(**kw):
    base = dict(modulus_GPa=20.0, strength_MPa=500.0, thickness_um=6.0, width_um=30.0, weakest_at=0.5,
                weakest_share=0.8, rest_share=0.95)
    return FiberMaterial(**{**base, **kw})


def mechanics(materials, lines, *, bonds=(), bond_strength_uN=(), params=None, sensors=None):
    arcs = [np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))]) for line in lines]
    return Mechanics(fibers=list(materials), arcs=arcs, bond_strength_uN=list(bond_strength_uN),
                     bond_arc_um=[b[2] for b in bonds], bond_fibers=[(b[0], b[1]) for b in bonds],
                     params=params or MechanicsParams(), jaw_length_um=200.0,
                     sensor_stiffness_N_per_m=sensors or {})


def no_crossing(b):
    raise AssertionError("no bond here")


def test_a_fiber_pulled_between_two_jaws_is_springs_in_series_from_its_slack_to_its_weakest_place():
    mat = material()
    m = mechanics([mat], [straight()], sensors={"S": 1000.0})
    m.hold("N", 0, 500.0, WELL_SEATED)
    m.hold("S", 0, 1500.0, WELL_SEATED)
    n_tip = np.array([500.0, 0.0, 10.0])
    free = 1000.0 - 200.0  # between the jaws' inner edges
    k_fiber = mat.modulus_GPa * mat.area_um2 / free * 1e3  # E A / L, N/m
    k = 1.0 / (1 / k_fiber + 2 / 4000.0 + 1 / 1000.0)  # the fiber, both grippers, S's sensor
    f = m.evaluate({"N": n_tip, "S": np.array([1500.0, 0.0, 10.0])}, no_crossing, 0.0)
    assert np.allclose(f["S"], 0.0)  # straight, not yet stretched
    f = m.evaluate({"N": n_tip, "S": np.array([1510.0, 0.0, 10.0])}, no_crossing, 1.0)
    assert f["S"][0] == pytest.approx(-k * 10.0, rel=1e-9)  # pulled back towards N
    assert f["N"][0] == pytest.approx(k * 10.0, rel=1e-9)
    assert m.chains[("tensile", 0)].stiffness_N_per_m == pytest.approx(k_fiber)
    # the weakest place (at half the fiber's length, inside the span) is 80 % as strong as the rest
    assert strength_at_jaw(WELL_SEATED, m.params) > 0.8
    breaks_at = mat.break_force_uN(0.8)
    m.evaluate({"N": n_tip, "S": np.array([1500.0 + breaks_at / k * 1.01, 0.0, 10.0])}, no_crossing, 2.0)
    assert [(f.kind, round(f.force_uN, 6)) for f in m.failures] == [("fiber broke", round(breaks_at, 6))]
    after = m.evaluate({"N": n_tip, "S": np.array([1600.0, 0.0, 10.0])}, no_crossing, 3.0)
    assert np.allclose(after["S"], 0.0)  # broken: nothing pulls any more


def test_a_squeezing_jaw_weakens_the_fiber_under_it_and_it_breaks_there():
    mat = material(weakest_at=0.95)  # its weakest place outside the span
    m = mechanics([mat], [straight()])
    hard = Seating(lateral_um=0.0, opening_um=100.0, angle_deg=0.0, straightness=1.0, squeeze_um=6.0)
    m.hold("N", 0, 500.0, WELL_SEATED)
    m.hold("S", 0, 1500.0, hard)
    for t, dx in enumerate(np.linspace(0.0, 200.0, 2001)):
        m.evaluate({"N": np.array([500.0, 0, 10.0]), "S": np.array([1500.0 + dx, 0, 10.0])}, no_crossing, t)
    (failure,) = m.failures
    assert failure.kind == "fiber broke at the jaw" and failure.gripper == "S"
    assert failure.force_uN == pytest.approx(mat.break_force_uN(strength_at_jaw(hard, m.params)))


def test_a_jaw_badly_seated_slides_past_its_friction_limit_in_stick_slip_and_nothing_breaks():
    mat = material(strength_MPa=5000.0)
    skew = Seating(lateral_um=35.0, opening_um=100.0, angle_deg=25.0, straightness=0.9, squeeze_um=2.0)
    assert jaw_hold_uN(skew, MechanicsParams()) < 0.5 * jaw_hold_uN(WELL_SEATED, MechanicsParams())
    m = mechanics([mat], [straight()])
    m.hold("N", 0, 500.0, WELL_SEATED)
    m.hold("S", 0, 1500.0, skew)
    forces = [-m.evaluate({"N": np.array([500.0, 0, 10.0]), "S": np.array([1500.0 + dx, 0, 10.0])},
                          no_crossing, t)["S"][0] for t, dx in enumerate(np.linspace(0.0, 300.0, 3001))]
    limit = m.holds["S"].limit_uN
    assert max(forces) <= limit * (1 + 1e-9) and not m.failures
    assert m.chains[("tensile", 0)].slips >= 3 and m.holds["S"].slip_um > 50.0
    assert min(forces[len(forces) // 2:]) >= 0.6 * limit  # it holds its kinetic share while it slides


def test_a_bond_pulled_by_a_third_jaw_breaks_at_its_shear_strength_and_then_nothing_pulls():
    primary, secondary = straight(), straight()[:, [1, 0, 2]] + np.array([1000.0, -1000.0, 20.0])
    # the secondary runs along y through x = 1000, crossing the primary at (1000, 0); W holds it at y = -600
    mat = material()
    m = mechanics([mat, mat], [primary, secondary], bonds=[(0, 1, (1000.0, 1000.0))], bond_strength_uN=[4000.0])
    m.hold("N", 0, 500.0, WELL_SEATED)
    m.hold("S", 0, 1500.0, WELL_SEATED)
    m.hold("W", 1, 400.0, WELL_SEATED)
    crossing = lambda b: np.array([1000.0, 0.0, 20.0])  # noqa: E731
    k_section = mat.modulus_GPa * mat.area_um2 / 600.0 * 1e3
    k = 1 / (1 / k_section + 1 / 20_000.0 + 1 / 4000.0)
    tips = {"N": np.array([500.0, 0, 10.0]), "S": np.array([1500.0, 0, 10.0])}
    m.evaluate({**tips, "W": np.array([1000.0, -600.0, 20.0])}, crossing, 0.0)  # as the jaws closed: no load
    f = m.evaluate({**tips, "W": np.array([1000.0, -601.0, 20.0])}, crossing, 0.0)
    assert f["W"][1] == pytest.approx(k * 1.0, rel=1e-6)  # pulled back towards the bond (+y)
    assert np.allclose(f["S"], 0.0)  # the primary is not pulled apart by N and S
    m.evaluate({**tips, "W": np.array([1000.0, -600.0 - 4000.0 / k * 1.02, 20.0])}, crossing, 1.0)
    assert [(f.kind, f.bond, f.force_uN) for f in m.failures] == [("bond broke", 0, 4000.0)]
    f = m.evaluate({**tips, "W": np.array([1000.0, -700.0, 20.0])}, crossing, 2.0)
    assert np.allclose(f["W"], 0.0)


def test_a_jaw_that_closed_beside_the_fibers_line_does_not_load_it():
    """The jaws centre the fiber as they close: a section drawn a little over is not stretched by it."""
    mat = material()
    m = mechanics([mat], [straight()])
    m.hold("N", 0, 500.0, WELL_SEATED)
    m.hold("S", 0, 1500.0, WELL_SEATED)
    tips = {"N": np.array([500.0, 0, 10.0]), "S": np.array([1500.0, 20.0, 10.0])}  # S closed 20 µm off the line
    assert np.allclose(m.evaluate(tips, no_crossing, 0.0)["S"], 0.0)
    tips["S"] = tips["S"] + np.array([1.0, 0.0, 0.0])
    assert np.linalg.norm(m.evaluate(tips, no_crossing, 1.0)["S"]) > 0  # pulled from there, it is


def test_a_probe_pushing_a_clamped_span_at_its_middle_meets_192_EI_over_L_cubed():
    mat = material()
    m = mechanics([mat], [straight()])
    m.hold("N", 0, 500.0, WELL_SEATED)
    m.hold("S", 0, 1500.0, WELL_SEATED)
    tips = {"N": np.array([500.0, 0, 10.0]), "S": np.array([1500.0, 0, 10.0])}
    heading = np.array([0.0, 1.0])  # W pushes along +y
    span_m = 800e-6
    k_beam = 192 * mat.bending_EI_Nm2 / span_m ** 3
    k = 1 / (1 / k_beam + 1 / 4000.0)
    f = m.evaluate({**tips, "W": np.array([1000.0, 5.0, 0.0])}, no_crossing, 0.0,
                   probes={"W": (np.array([1000.0, 5.0, 0.0]), heading, 250.0)})
    assert f["W"][1] == pytest.approx(-k * 5.0, rel=1e-6)  # the span pushes back
    assert m.chains[("probe", 0)].bending_EI_Nm2 == pytest.approx(20e9 * 6e-6 * (30e-6) ** 3 / 12)
    f = m.evaluate({**tips, "W": np.array([1000.0, -5.0, 0.0])}, no_crossing, 1.0,
                   probes={"W": (np.array([1000.0, -5.0, 0.0]), heading, 250.0)})
    assert np.allclose(f["W"], 0.0)  # not yet at the fiber


def test_a_pull_runs_through_the_fiber_where_the_jaws_hold_it_not_through_their_bottom():
    """W's jaws closed with their bottom 60 µm below the secondary (the fiber held high in them): the pull's line,
    and so the force's direction and the chord that stretches, start at the fiber, level with the bond."""
    primary, secondary = straight(), straight()[:, [1, 0, 2]] + np.array([1000.0, -1000.0, 20.0])
    mat = material()
    m = mechanics([mat, mat], [primary, secondary], bonds=[(0, 1, (1000.0, 1000.0))], bond_strength_uN=[1e9])
    m.hold("N", 0, 500.0, WELL_SEATED)
    m.hold("S", 0, 1500.0, WELL_SEATED)
    w_tip = np.array([1000.0, -600.0, -40.0])  # the jaw's bottom, 60 µm under the fiber (z = 20)
    m.hold("W", 1, 400.0, WELL_SEATED, tip_um=w_tip, fiber_at_um=np.array([1000.0, -600.0, 20.0]))
    crossing = lambda b: np.array([1000.0, 0.0, 20.0])  # noqa: E731
    tips = {"N": np.array([500.0, 0, 10.0]), "S": np.array([1500.0, 0, 10.0])}
    m.evaluate({**tips, "W": w_tip}, crossing, 0.0)  # as the jaws closed: no load
    f = m.evaluate({**tips, "W": w_tip + np.array([0.0, -2.0, 0.0])}, crossing, 1.0)
    k_section = mat.modulus_GPa * mat.area_um2 / 600.0 * 1e3
    k = 1 / (1 / k_section + 1 / 20_000.0 + 1 / 4000.0)
    assert f["W"][1] == pytest.approx(k * 2.0, rel=1e-6)  # level: all of the travel stretches it
    assert abs(f["W"][2]) < 1e-9  # and the force has no vertical part (from the jaws' bottom it would: 0.1)
