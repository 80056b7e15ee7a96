"""The force tests scored against the simulator's truth: a fiber break is named by the standard's rule
applied to where it truly happened (within 50 µm of a jaw: at the jaw, whatever broke it), and what failed
(the simulator's mechanism) is scored beside it, never folded into it."""

from __future__ import annotations

import pytest

from fibrobot_core.automation.force_tests import standard_category
from fibrobot_core.station.measurements import score


@pytest.mark.parametrize(("mechanism", "distance", "category"), [
    ("fiber broke", 23.0, "fiber broke at the jaw"),  # the span's weak place, 23 µm from the jaw's edge
    ("fiber broke", 50.0, "fiber broke at the jaw"),  # the rule is "within 50 µm"
    ("fiber broke", 50.5, "fiber broke"),
    ("fiber broke at the jaw", 0.0, "fiber broke at the jaw"),  # the squeezed fiber at the jaw's inner edge
    ("fiber broke at the jaw", 80.0, "fiber broke"),  # (the place decides, not the mechanism)
    ("jaw slipped", 10.0, "jaw slipped"),
])
def test_the_standards_category_follows_the_true_place_of_the_break(mechanism, distance, category):
    assert standard_category(mechanism, distance) == category


def _test(measured: str, mechanism: str, distance: float | None = None) -> dict:
    truth = {"failure_mode": mechanism, "peak_force_uN": 1000.0, "stiffness_N_per_m": 100.0}
    if distance is not None:
        truth["break_distance_from_jaw_um"] = distance
        truth["standard_failure_mode"] = standard_category(mechanism, distance)
    return {"failure_mode": measured, "peak_force_uN": 1000.0, "stiffness_N_per_m": 100.0, "truth": truth}


def test_a_span_break_near_a_jaw_named_at_the_jaw_is_right_by_the_standard_and_a_miss_of_the_mechanism():
    tested = [_test("fiber broke at the jaw", "fiber broke", 23.0),  # right by the standard's rule
              _test("fiber broke", "fiber broke", 300.0),
              _test("fiber broke", "fiber broke", 30.0),  # the measured place was off: a miss either way
              _test("nothing broke within the limit", "nothing broke within the limit"),
              {"failure_mode": "unclear", "truth": {"failure_mode": "nothing loaded", "peak_force_uN": 0.0}}]
    s = score(tested)
    assert s["n"] == 5
    assert s["failure_mode_right"] == pytest.approx(3 / 5)
    assert s["failure_mode_confusion"] == {"fiber broke at the jaw -> fiber broke": 1, "nothing loaded -> unclear": 1}
    assert s["mechanism_right"] == pytest.approx(3 / 5)
    assert s["mechanism_confusion"] == {"fiber broke -> fiber broke at the jaw": 1, "nothing loaded -> unclear": 1}
