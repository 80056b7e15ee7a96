"""A step's time limit covers its computation but not numba compiling kernels
(a cold compile cache on a fresh machine), and the warm-up compiles them all."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from numba import njit
from numba.core.event import trigger_event

from fibrobot_core.automation import sequence
from fibrobot_core.automation.control import SequenceControl, StepTimeout, compile_s
from fibrobot_core.clock import VirtualClock
from tests.conftest import ROOT


def _fresh_kernel(k: float):
    """A kernel numba has never compiled (not cached): its first call compiles it."""

    def kernel(x):
        s = 0.0
        for i in range(x.size):
            s += np.sqrt(abs(x[i])) * k
        return s

    return njit(kernel)


def test_a_hung_computation_still_times_out():
    control = SequenceControl()
    control.start_step("detect", 0.2, VirtualClock())
    time.sleep(0.4)  # computing, on a clock that only moves when slept on: the wall time counts
    with pytest.raises(StepTimeout, match="step 'detect' took longer than its 0.2 s"):
        control.checkpoint()


def test_time_spent_compiling_does_not_count_and_the_limit_still_applies_otherwise():
    control = SequenceControl()
    _fresh_kernel(0.5)(np.ones(3))  # numba itself set up outside the step
    limit = 0.5
    control.start_step("detect", limit, VirtualClock())
    c0, k = compile_s(), 1.0
    while compile_s() - c0 <= limit:  # compiling kernels, longer than the step may take
        _fresh_kernel(k)(np.ones(3))
        k += 1.0
        control.checkpoint()
    control.checkpoint()  # no timeout: compilation is not the step's time
    assert control.step_elapsed_s() < limit
    time.sleep(limit)  # and computation beyond the limit is
    with pytest.raises(StepTimeout):
        control.checkpoint()


def test_compilation_on_another_thread_and_while_paused_is_counted_once():
    import threading

    control = SequenceControl()
    control.start_step("detect", 0.3, VirtualClock())

    def compiling():  # a compilation as numba announces it, 0.4 s long
        with trigger_event("numba:compile", data={"dispatcher": None, "args": (), "return_type": None}):
            time.sleep(0.4)

    other = threading.Thread(target=compiling)  # e.g. the live analysis compiling: the step waits for numba's lock
    other.start()
    other.join()
    control.checkpoint()  # not counted
    control.pause()

    def compiling_then_resume():
        compiling()
        control.resume()

    threading.Thread(target=compiling_then_resume).start()
    control.checkpoint()  # paused while the other thread compiles
    time.sleep(0.35)  # then computing past the limit: counted (the compilation while paused is not taken off again)
    with pytest.raises(StepTimeout):
        control.checkpoint()


def test_a_detection_that_hangs_ends_the_cycle_as_a_fault(wet_rig, monkeypatch):
    real_detect = sequence.detect

    def hanging(*args, **kwargs):
        time.sleep(1.0)
        return real_detect(*args, **kwargs)

    monkeypatch.setattr(sequence, "detect", hanging)
    monkeypatch.setattr(sequence, "FIBER_TABLE", tuple(
        sequence.Step(s.name, s.run, 0.5 if s.name == "detect" else s.limit_s) for s in sequence.FIBER_TABLE))
    result = wet_rig.cycle(0)
    assert result.outcome == "fault"
    assert result.cause == "detect: step 'detect' took longer than its 0.5 s"
    assert result.safe_state == []  # every tip raised to the safe height


@pytest.mark.slow
def test_the_warm_up_compiles_every_kernel_a_cycle_uses(tmp_path):
    """On a cold compile cache (a fresh NUMBA_CACHE_DIR), after the warm-up an analysis of
    both views and a dry cycle's kernels compile nothing more."""
    script = """
import numpy as np
from numba.core.event import install_recorder
from fibrobot_core.automation.warmup import compiled_kernels, warm_up_kernels
from fibrobot_core.station.station import Station
from tests.conftest import FAST_CALIBRATION

first = warm_up_kernels()
assert first.compiled >= 15, first
with install_recorder("numba:compile") as rec:
    auto = Station("bond", calibration_settings=FAST_CALIBRATION)
    try:
        result = auto.cycle(0)
    finally:
        auto.close()
print(first.compiled, sorted(compiled_kernels(rec.buffer)))
assert not compiled_kernels(rec.buffer)
"""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    run = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
