"""The force tests' histograms as numbers (no Qt): which tests a quantity counts, which it marks as censored
and which it leaves out and why; the bins; the units the axis says."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_gui.force_quantities import QUANTITIES, axis_label, histogram, note, quantities


def _test(kind="tensile", peak_uN=8000.0, role="value", mode="fiber broke", excluded=None, **more) -> dict:
    broke = role == "value"
    return {"kind": kind, "peak_force_uN": peak_uN, "strength_role": role, "failure_mode": mode,
            "excluded": excluded, "stiffness_N_per_m": peak_uN / 40.0,
            "work_to_break_nJ": peak_uN * 0.02 if broke else None,
            "displacement_at_break_um": peak_uN / 30.0 if broke else None, **more}


def test_a_strength_counts_the_breaks_marks_the_censored_and_leaves_out_jaw_breaks_and_exclusions():
    tests = [_test(peak_uN=p) for p in (5000.0, 6000.0, 7000.0)]
    tests += [_test(peak_uN=9000.0, role="censored", mode="jaw slipped"),
              _test(peak_uN=3000.0, role="excluded", mode="fiber broke at the jaw"),
              _test(peak_uN=4000.0, role="excluded", mode="unclear"),
              _test(peak_uN=6500.0, excluded="the fiber was damaged before the test"),  # a break, but excluded
              _test("bond-shear", 900.0, mode="bond broke")]  # another kind
    h = histogram(tests, "tensile", "peak_force_uN")
    assert h.tests == 7 and h.n_counted == 3 and h.n_censored == 1
    assert h.left_out == {"broke at the jaw": 1, "unclear": 1, "by the operator": 1}
    assert h.counted.sum() + h.censored.sum() == 4 and len(h.edges) == len(h.counted) + 1
    assert h.edges[0] == pytest.approx(5.0) and h.edges[-1] == pytest.approx(9.0)  # in mN
    assert h.censored[-1] == 1  # the slipped test at the top bin, apart from the breaks
    text = note(h)
    assert "3 broke" in text and "1 did not break" in text and "orange" in text
    assert "left out: 1 broke at the jaw, 1 by the operator, 1 unclear" in text


def test_break_quantities_a_censored_test_has_none_of_and_stiffness_counting_every_test_not_excluded():
    tests = [_test(peak_uN=p) for p in (5000.0, 6000.0)]
    tests += [_test(peak_uN=9000.0, role="censored", mode="nothing broke within the limit"),
              _test(peak_uN=3000.0, role="excluded", mode="fiber broke at the jaw"),
              _test(peak_uN=6500.0, excluded="damaged")]
    work = histogram(tests, "tensile", "work_to_break_nJ")
    assert (work.n_counted, work.n_censored, work.unbroken, work.no_value) == (2, 0, 1, 0)  # the limit: no break
    assert "1 did not break (no work to break)" in note(work)
    assert note(work, short=True) == "2 broke, 1 did not; 2 left out"
    stiffness = histogram(tests, "tensile", "stiffness_N_per_m")
    # the loading line is measured whatever broke after: the jaw break counts, the operator's exclusion not
    assert (stiffness.n_counted, stiffness.n_censored, stiffness.left_out) == (4, 0, {"by the operator": 1})
    assert note(stiffness).startswith("4 tests")


def test_each_kind_offers_its_quantities_with_units_strain_and_stress_only_where_a_test_has_them():
    labels = {kind: [axis_label(q) for q in quantities(kind)] for kind in QUANTITIES}
    assert labels["bond-shear"] == ["peak force (mN)", "stiffness (N/m)", "work to break (nJ)",
                                    "displacement at break (µm)"]
    assert labels["tensile"] == labels["bond-shear"]  # no strain nor stress in these tests' dicts
    assert labels["bending"] == ["bending stiffness EI (10⁻¹² N·m²)", "stiffness (N/m)", "peak load (µN)"]
    tests = [_test(strain_at_break=0.031, stress_MPa=310.0), _test(strain_at_break=0.025)]
    keys = [q.key for q in quantities("tensile", tests)]
    assert keys[:3] == ["peak_force_uN", "stress_MPa", "strain_at_break"]
    strain = histogram(tests, "tensile", "strain_at_break")
    assert strain.edges[0] == pytest.approx(2.5) and strain.edges[-1] == pytest.approx(3.1)  # in %


def test_bending_tests_measure_stiffness_not_strength_all_of_them_count():
    tests = [_test("bending", 60.0, role="excluded", mode="nothing broke within the limit", bending_EI_Nm2=ei)
             for ei in (5.2e-13, 6.5e-13, 7.0e-13)]
    h = histogram(tests, "bending", "bending_EI_Nm2")
    assert h.n_counted == 3 and not h.left_out
    assert h.edges[0] == pytest.approx(0.52) and h.edges[-1] == pytest.approx(0.70)  # in 1e-12 N·m²


def test_bins_one_value_gets_one_bin_around_it_many_at_most_twelve_and_no_test_no_bins():
    one = histogram([_test(peak_uN=7000.0)], "tensile", "peak_force_uN")
    assert one.counted.tolist() == [1] and one.edges[0] < 7.0 < one.edges[1]
    many = histogram([_test(peak_uN=p) for p in np.linspace(1000.0, 20000.0, 5000)], "tensile", "peak_force_uN")
    assert len(many.counted) == 12 and many.n_counted == 5000
    none = histogram([], "bond-shear", "peak_force_uN")
    assert none.n_counted == 0 and len(none.edges) == 0 and note(none) == "no bond-shear test yet"
    with pytest.raises(KeyError):
        histogram([], "bending", "work_to_break_nJ")
