"""A force curve's reading on hand-made curves whose answers are known by construction (not simulator curves)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fibrobot_core.analysis.force_curve import (
    DEFAULT_CURVE,
    CurveParams,
    Reimaging,
    analyze_curve,
    bending_stiffness,
    excluded_from_strength,
    failure_mode,
    strain_at_break,
    strength_role,
    stress_MPa,
)
from fibrobot_core.errors import BadInputError, ParameterError
from fibrobot_core.params import params_from_mapping


def ramp_and_drop(slope_N_per_m=100.0, break_um=10.0, step_um=0.1, after_um=2.0, residual_uN=0.0):
    """A linear ramp from (0, 0) that drops to ``residual_uN`` on the sample after ``break_um``."""
    x = np.arange(0.0, break_um + after_um + step_um / 2, step_um)
    f = np.where(x <= break_um + 1e-9, slope_N_per_m * x, residual_uN)
    return x, f, np.arange(x.size) * 0.1


def with_preload(x, f, t, rest_s=5.0, rate_hz=100.0):
    """The same pull after ``rest_s`` of the jaw at rest (zero force)."""
    t_rest = np.arange(0.0, rest_s, 1.0 / rate_hz)
    return (np.concatenate([np.full(t_rest.size, x[0]), x]), np.concatenate([np.zeros(t_rest.size), f]),
            np.concatenate([t_rest, rest_s + t - t[0]]))


# --- a clean break: the numbers a strength table is made of

def test_a_linear_ramp_with_a_sharp_drop_gives_its_peak_stiffness_break_and_work_exactly():
    x, f, t = ramp_and_drop(slope_N_per_m=100.0, break_um=10.0)
    r = analyze_curve(x, f, t, "bond-shear")
    assert r.failure_mode == "broke" and "sharp drop" in r.why
    assert r.peak_force_uN == pytest.approx(1000.0)
    assert r.displacement_at_peak_um == pytest.approx(10.0)
    assert r.stiffness_N_per_m == pytest.approx(100.0, rel=1e-9)
    assert r.displacement_at_break_um == pytest.approx(10.0) and x[r.break_index] == pytest.approx(10.0)
    assert r.onset_um == pytest.approx(0.0, abs=1e-9)
    # ½·F·x = ½ · 1000 µN · 10 µm = 5000 µN·µm = 5e-9 J = 5 nJ
    assert r.work_to_break_nJ == pytest.approx(5.0, rel=1e-9)


def test_the_work_is_in_nanojoules_for_a_bond_sized_break():
    # a 5 mN bond over 20 µm: ½ · 5000 µN · 20 µm = 5e4 µN·µm = 5e-8 J = 50 nJ
    x, f, t = ramp_and_drop(slope_N_per_m=250.0, break_um=20.0)
    assert analyze_curve(x, f, t, "bond-shear").work_to_break_nJ == pytest.approx(50.0, rel=1e-9)


def test_a_drop_that_keeps_more_than_the_remaining_share_is_not_a_break_unless_the_share_says_so():
    x, f, t = ramp_and_drop(residual_uN=400.0)  # a 60 % drop; a break needs 70 % by default
    assert analyze_curve(x, f, t, "tensile").failure_mode != "broke"
    loose = dataclasses.replace(DEFAULT_CURVE, break_remaining_share=0.5)
    assert analyze_curve(x, f, t, "tensile", params=loose).failure_mode == "broke"


def test_a_gradual_unloading_over_many_micrometres_is_not_a_break():
    x = np.linspace(0.0, 40.0, 401)
    f = np.where(x <= 10, 100 * x, np.clip(1000 - 40 * (x - 10), 0, None))  # 1000 µN -> 0 over 25 µm
    r = analyze_curve(x, f, np.arange(x.size) * 0.1, "tensile")
    assert r.failure_mode == "unclear" and "gradually" in r.why and r.break_index is None


def test_the_sensors_compliance_is_taken_out_of_the_stiffness():
    # a 100 N/m fiber pulled through a 200 N/m sensor: the stage sees 1/(1/100 + 1/200) = 66.7 N/m
    f = np.linspace(0.0, 1000.0, 101)
    compliance = 1 / 200.0  # µm/µN
    x_stage = f / 100.0 + f * compliance
    t = np.arange(f.size) * 0.1
    assert analyze_curve(x_stage, f, t, "tensile").stiffness_N_per_m == pytest.approx(200 / 3, rel=1e-9)
    r = analyze_curve(x_stage, f, t, "tensile", system_compliance_um_per_uN=compliance)
    assert r.stiffness_N_per_m == pytest.approx(100.0, rel=1e-9)
    assert r.displacement_at_peak_um == pytest.approx(10.0)


# --- slip, no break, nothing

def test_a_ramp_then_a_stick_slip_sawtooth_is_a_slip_with_its_drops_counted():
    x = np.linspace(0.0, 60.0, 6001)
    f = np.where(x < 10, 100 * x, 800 + 200 * (((x - 10) % 5) / 5))  # 10 teeth of 800 -> 1000 µN, 5 µm each
    r = analyze_curve(x, f, np.arange(x.size) * 0.01, "tensile")
    assert r.failure_mode == "slipped" and "sawtooth" in r.why
    assert r.slip_events == 10
    assert r.break_index is None and r.displacement_at_break_um is None and r.work_to_break_nJ is None
    assert r.peak_force_uN == pytest.approx(1000.0, rel=1e-3)
    assert r.stiffness_N_per_m == pytest.approx(100.0, rel=1e-9)


def test_a_ramp_then_a_noisy_plateau_is_a_slip_without_drops():
    rng = np.random.default_rng(1)
    x = np.linspace(0.0, 60.0, 3001)
    f = np.minimum(100 * x, 1000.0) + rng.normal(0.0, 2.0, x.size)
    r = analyze_curve(x, f, np.arange(x.size) * 0.02, "tensile")
    assert r.failure_mode == "slipped" and "plateau" in r.why and r.slip_events == 0


def test_a_ramp_that_never_drops_broke_nothing_within_the_limit():
    x = np.linspace(0.0, 50.0, 501)
    f = 100 * x + 0.5 * x**2  # stiffening a little, still rising at the end
    r = analyze_curve(x, f, np.arange(x.size) * 0.1, "tensile")
    assert r.failure_mode == "no-break" and "still loading" in r.why
    assert r.peak_force_uN == pytest.approx(f[-1]) and r.displacement_at_peak_um == pytest.approx(50.0)
    assert r.break_index is None and r.work_to_break_nJ is None


def test_noise_alone_is_nothing_unclear():
    rng = np.random.default_rng(2)
    x = np.linspace(0.0, 50.0, 501)
    r = analyze_curve(x, rng.normal(0.0, 1.0, x.size), np.arange(x.size) * 0.1, "bond-shear")
    assert r.failure_mode == "unclear" and "noise" in r.why
    assert r.stiffness_N_per_m is None and r.break_index is None
    mode, why = failure_mode(r, "bond-shear", Reimaging(bond_separated=True, fiber_continuous_between_jaws=True))
    assert mode == "unclear" and excluded_from_strength(mode, "bond-shear")


def test_noise_above_the_floor_is_still_nothing_when_the_preload_says_how_noisy_the_sensor_is():
    rng = np.random.default_rng(3)
    x, f, t = with_preload(np.linspace(0.0, 50.0, 5001), np.zeros(5001), np.arange(5001) * 0.01)
    f = f + rng.normal(0.0, 5.0, f.size)  # peaks near 20 µN, above the 10 µN floor: 6 sigma is 30 µN
    r = analyze_curve(x, f, t, "tensile")
    assert r.failure_mode == "unclear" and r.noise_uN == pytest.approx(5.0, rel=0.1)


# --- baseline and drift

def test_a_noisy_drifting_ramp_gives_its_stiffness_within_2_percent_and_its_drift():
    rng = np.random.default_rng(4)
    speed_um_per_s, slope, drift, offset = 1.0, 100.0, 5.0, 37.0  # uncorrected, the drift biases k by 5 N/m
    t_pull = np.arange(0.0, 60.0, 0.01)
    x_pull = speed_um_per_s * t_pull
    f_pull = np.where(x_pull <= 50.0, slope * x_pull, 0.0)
    x, f, t = with_preload(x_pull, f_pull, t_pull, rest_s=10.0)
    measured = f + offset + drift * t + rng.normal(0.0, 5.0, f.size)
    r = analyze_curve(x, measured, t, "tensile")
    assert r.drift_uN_per_s == pytest.approx(drift, abs=0.2)
    assert r.baseline_uN == pytest.approx(offset + drift * 10.0, abs=2.0)  # the reading when the pull began
    assert r.noise_uN == pytest.approx(5.0, rel=0.1)
    assert r.stiffness_N_per_m == pytest.approx(slope, rel=0.02)
    assert r.failure_mode == "broke" and r.displacement_at_break_um == pytest.approx(50.0, abs=0.15)  # σ/k = 0.05 µm
    assert r.peak_force_uN == pytest.approx(5000.0, abs=100.0)
    assert not r.notes


def test_a_pull_sampled_finely_from_the_first_sample_is_not_taken_for_a_rest():
    x = np.linspace(0.0, 20.0, 20001)  # 1 nm a sample: the first 20 samples stay within the rest tolerance
    r = analyze_curve(x, 100 * x, np.arange(x.size) * 0.001, "tensile")
    assert r.baseline_uN is None and r.drift_uN_per_s is None
    assert r.stiffness_N_per_m == pytest.approx(100.0, rel=1e-9)


# --- what broke: the curve and the images

BROKE = analyze_curve(*ramp_and_drop(), "bond-shear")
SLIPPED = analyze_curve(np.linspace(0, 60, 601), np.minimum(100 * np.linspace(0, 60, 601), 1000.0),
                        np.arange(601) * 0.1, "tensile")
NO_BREAK = analyze_curve(np.linspace(0, 50, 501), 100 * np.linspace(0, 50, 501), np.arange(501) * 0.1, "tensile")


@pytest.mark.parametrize("kind, seen, mode", [
    ("bond-shear", Reimaging(fiber_continuous_between_jaws=True, bond_separated=True), "bond broke"),
    ("bond-shear", Reimaging(fiber_continuous_between_jaws=False, break_distance_from_jaw_um=300.0,
                             bond_separated=False), "fiber broke"),
    ("bond-shear", Reimaging(fiber_continuous_between_jaws=True, bond_separated=False), "jaw slipped"),
    ("tensile", Reimaging(fiber_continuous_between_jaws=False, break_distance_from_jaw_um=120.0), "fiber broke"),
    ("tensile", Reimaging(fiber_continuous_between_jaws=False, break_distance_from_jaw_um=50.0),
     "fiber broke at the jaw"),
    ("tensile", Reimaging(fiber_continuous_between_jaws=False, break_distance_from_jaw_um=10.0),
     "fiber broke at the jaw"),
    ("tensile", Reimaging(fiber_continuous_between_jaws=True), "jaw slipped"),
    ("tensile", Reimaging(fiber_continuous_between_jaws=False), "unclear"),  # where it broke is not known
    ("tensile", Reimaging(), "unclear"),
    ("tensile", None, "unclear"),
])
def test_a_break_is_named_by_what_the_images_after_it_show(kind, seen, mode):
    got, why = failure_mode(BROKE, kind, seen)
    assert got == mode and why


def test_the_jaw_distance_is_a_parameter():
    seen = Reimaging(fiber_continuous_between_jaws=False, break_distance_from_jaw_um=80.0)
    assert failure_mode(BROKE, "tensile", seen)[0] == "fiber broke"
    near = dataclasses.replace(DEFAULT_CURVE, jaw_break_distance_um=100.0)
    assert failure_mode(BROKE, "tensile", seen, params=near)[0] == "fiber broke at the jaw"


def test_slips_and_pulls_to_the_limit_keep_their_mode_unless_the_images_disagree():
    assert failure_mode(SLIPPED, "tensile", None)[0] == "jaw slipped"
    assert failure_mode(NO_BREAK, "tensile", Reimaging(fiber_continuous_between_jaws=True))[0] == \
        "nothing broke within the limit"
    mode, why = failure_mode(NO_BREAK, "bond-shear", Reimaging(bond_separated=True))
    assert mode == "unclear" and "bond separated" in why


def test_which_tests_count_for_strength():
    assert strength_role("fiber broke", "tensile") == "value"
    assert excluded_from_strength("fiber broke at the jaw")  # the standard practice
    assert excluded_from_strength("unclear", "bond-shear")
    assert strength_role("jaw slipped", "tensile") == "censored"  # held at least its peak
    assert strength_role("nothing broke within the limit", "tensile") == "censored"
    assert strength_role("bond broke", "bond-shear") == "value"
    assert strength_role("fiber broke at the jaw", "bond-shear") == "censored"  # the bond held that much
    assert excluded_from_strength("fiber broke", "bending")
    with pytest.raises(BadInputError, match="not one of"):
        strength_role("snapped", "tensile")


# --- bending, strain, stress

def test_bending_stiffness_by_hand_for_both_beam_models():
    # 100 µN, 10 µm at the middle of a 1000 µm span: F·L³/δ = 100 · 1e9 / 10 µN·µm² = 1e10 · 1e-18 N·m²
    assert bending_stiffness(100.0, 10.0, 1000.0, model="clamped") == pytest.approx(1e-8 / 192, rel=1e-12)
    assert bending_stiffness(100.0, 10.0, 1000.0, model="simply-supported") == pytest.approx(1e-8 / 48, rel=1e-12)
    # a beam of E = 20 GPa, I = 5.4e-22 m⁴ (a 30 × 6 µm ribbon): EI = 1.08e-11 N·m²
    ei, span_m = 20e9 * 5.4e-22, 400e-6
    deflection_um = np.linspace(0.5, 5.0, 10)
    force_uN = 192 * ei * (deflection_um * 1e-6) / span_m**3 * 1e6
    assert bending_stiffness(force_uN, deflection_um, 400.0) == pytest.approx(ei, rel=1e-9)
    with pytest.raises(BadInputError, match="beam model"):
        bending_stiffness(100.0, 10.0, 1000.0, model="free")


def test_strain_at_break_is_counted_from_the_slack_taken_up():
    x = np.arange(0.0, 16.05, 0.1)
    f = np.where(x <= 14.0 + 1e-9, np.clip(100.0 * (x - 4.0), 0.0, None), 0.0)  # 4 µm slack, taut 10 µm to break
    r = analyze_curve(x, f, np.arange(x.size) * 0.1, "tensile")
    assert r.onset_um == pytest.approx(4.0, abs=1e-6) and r.displacement_at_break_um == pytest.approx(14.0)
    assert strain_at_break(r, free_length_um=500.0) == pytest.approx(10.0 / 500.0)
    assert strain_at_break(NO_BREAK, free_length_um=500.0) is None


def test_stress_over_a_collapsed_ribbon():
    # 100 mN over a 30 µm wide ribbon 6 µm thick: 1e5 µN / 180 µm² = 555.6 MPa
    assert stress_MPa(1e5, 30.0) == pytest.approx(1e5 / 180.0)
    thin = dataclasses.replace(DEFAULT_CURVE, ribbon_thickness_ratio=0.1)
    assert stress_MPa(1e5, 30.0, params=thin) == pytest.approx(2 * 1e5 / 180.0)
    assert np.allclose(stress_MPa(np.array([1e5, 2e5]), 30.0), [1e5 / 180, 2e5 / 180])
    with pytest.raises(BadInputError, match="ribbon"):
        stress_MPa(1e5, 30.0, model="tube")


# --- inputs that cannot be analysed

GOOD = ramp_and_drop()


@pytest.mark.parametrize("change, words", [
    (lambda x, f, t: (x, np.where(np.arange(f.size) == 7, np.nan, f), t), "NaN"),
    (lambda x, f, t: ([], [], []), "0 sample"),
    (lambda x, f, t: (x, f[:-1], t), "same"),
    (lambda x, f, t: (np.where(np.arange(x.size) == 50, x - 3.0, x), f, t), "goes back"),
    (lambda x, f, t: (x[:4], f[:4], t[:4]), "at least 5"),
    (lambda x, f, t: (x, f, t[::-1]), "t_s does not increase"),
    (lambda x, f, t: (x, np.stack([f, f]), t), "one-dimensional"),
])
def test_bad_inputs_are_refused_with_what_was_wrong(change, words):
    with pytest.raises(BadInputError, match=words):
        analyze_curve(*change(*GOOD), "tensile")


def test_an_unknown_kind_and_a_bad_compliance_are_refused():
    with pytest.raises(BadInputError, match="bond-shear, tensile, bending"):
        analyze_curve(*GOOD, "peel")
    with pytest.raises(BadInputError, match="compliance"):
        analyze_curve(*GOOD, "tensile", system_compliance_um_per_uN=-1.0)


def test_the_parameters_load_from_a_table_and_refuse_an_empty_fit_range():
    assert params_from_mapping(CurveParams, {"break_window_um": 5.0}).break_window_um == 5.0
    with pytest.raises(ParameterError, match="fit_low_share"):
        params_from_mapping(CurveParams, {"fit_low_share": 0.6, "fit_high_share": 0.5})
