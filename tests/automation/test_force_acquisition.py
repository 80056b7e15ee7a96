"""The recorder samples force and position together: each force reading bracketed by position
readings and the positions interpolated at its instant, on a fixed schedule at the rate asked, the
test ended by its drop, its limit or its sensor's range."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.automation.force_acquisition import CurveRecorder, EndOfTest, drop_or_limit
from fibrobot_core.clock import VirtualClock
from fibrobot_core.hardware.force_sensors import ForceSample


class Slow:
    """A sensor whose query takes 2 ms and an axis whose takes 3 ms, the axis moving at 10 µm/s."""

    def __init__(self, clock, load=lambda x: 0.0):
        self.clock, self.load = clock, load

    def read(self):
        t0 = self.clock.now()
        self.clock.sleep(0.002)
        return ForceSample(self.load(self.where(t0 + 0.001)), t0, self.clock.now())

    def where(self, t):
        return 10.0 * t

    def position(self):
        self.clock.sleep(0.0015)
        x = self.where(self.clock.now())
        self.clock.sleep(0.0015)
        return x


def test_positions_are_interpolated_at_each_force_reading_on_a_fixed_schedule():
    clock = VirtualClock()
    dev = Slow(clock)
    rec = CurveRecorder(dev, {"W.y": dev}, clock, rate_hz=100.0)
    rec.sample_for(1.0)
    a = rec.arrays()
    assert len(a["t_s"]) in (100, 101) and rec.achieved_rate_hz == pytest.approx(100.0, rel=0.01)
    # the position at the force's instant, though read 3.5 ms after it
    assert np.allclose(a["W.y_um"], 10.0 * a["t_s"], atol=1e-9)
    assert rec.max_skew_ms == pytest.approx(1.0)  # half the force query


def test_a_pull_ends_at_the_drop_at_its_limit_or_short_of_the_sensors_range():
    clock = VirtualClock()
    dev = Slow(clock, load=lambda x: 100.0 * x if x < 5.0 else 10.0)  # breaks at 5 µm, 500 µN
    rec = CurveRecorder(dev, {"W.y": dev}, clock, rate_hz=200.0,
                        stop_when=drop_or_limit(0.3, 50.0, lambda r: r.position_now_um("W.y"), 100.0))
    check = rec.during()
    with pytest.raises(EndOfTest, match="fell to 10 µN from its peak of 49"):
        for _ in range(1000):
            check()
    limit = drop_or_limit(0.3, 50.0, lambda r: r.position_now_um("W.y"), 2.0)
    rec2 = CurveRecorder(dev, {"W.y": dev}, clock, rate_hz=200.0, stop_when=limit)
    with pytest.raises(EndOfTest, match="displacement limit of 2 µm"):
        for _ in range(1000):
            rec2.during()()
    full = drop_or_limit(0.3, 50.0, lambda r: 0.0, 100.0, max_uN=45.0)
    clock2 = VirtualClock()
    dev2 = Slow(clock2, load=lambda x: 100.0 * x)
    rec3 = CurveRecorder(dev2, {"W.y": dev2}, clock2, rate_hz=200.0, stop_when=full)
    with pytest.raises(EndOfTest, match="near its range"):
        for _ in range(1000):
            rec3.during()()
    assert max(rec3.force_uN) < 50.0


class Instant:
    """A sensor and an axis read in no time (the simulated rig's, on the virtual clock)."""

    def __init__(self, clock):
        self.clock = clock

    def read(self):
        t = self.clock.now()
        return ForceSample(1.0, t, t)

    def position(self):
        return 0.0


def test_after_the_clock_jumped_the_next_sample_is_a_period_later_never_at_the_same_instant():
    """Time passing outside the sampling (a move's poll waiting out a reply's timeout, the stop at a test's
    end) left the recorder more than a period behind: it used to take the next sample at once, at the very
    instant of the late one on a clock whose reads take no time -- two samples with one time stamp, a curve
    the analysis refuses (the tensile test of seed 130 at f6e8f1d: 'unclear')."""
    clock = VirtualClock()
    dev = Instant(clock)
    rec = CurveRecorder(dev, {"S.y": dev}, clock, rate_hz=100.0)
    check = rec.during()
    for _ in range(5):
        check()
        clock.sleep(0.083)  # between polls: more than a period passes
    rec.sample_for(0.3)
    t = np.asarray(rec.t_s)
    assert np.all(np.diff(t) > 0), t
    assert np.diff(t).min() == pytest.approx(0.01)  # a period apart at least: no burst to catch up
