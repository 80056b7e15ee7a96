"""Pause, resume and abort of a running sequence, from any thread.

The sequence calls :meth:`SequenceControl.checkpoint` between its steps and
at every poll of a moving axis: an abort raises :class:`Aborted` there at
once, a pause holds the sequence there until resumed (or aborted), and a
step that has overrun its time raises :class:`StepTimeout`.  Stop-all does
not go through here: it goes straight to the controllers
(:meth:`~fibrobot_core.hardware.rig.Rig.stop_all`), ahead of anything queued.

A step's time is clock time plus computation, less the time spent compiling
numba kernels (:func:`compile_s`): a cold compile cache on a fresh machine
compiles the kernels inside the first cycle's steps, which is not the step
taking too long (and :func:`~fibrobot_core.automation.warmup.warm_up_kernels`
compiles them up front).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace

from fibrobot_core.clock import is_virtual
from fibrobot_core.errors import FibrobotError


class Aborted(FibrobotError):
    """The operator aborted the sequence."""


class StepTimeout(FibrobotError):
    """A step took longer than its time allows."""


class _CompileClock:
    """The wall time during which any thread compiles a numba kernel (numba's
    "numba:compile" events; nested and overlapping compilations count once)."""

    def __init__(self):
        from numba.core import event

        clock = self

        class Listener(event.Listener):
            def on_start(self, _event):
                clock._started()

            def on_end(self, _event):
                clock._ended()

        self._lock = threading.Lock()
        self._depth = 0
        self._since = 0.0
        self._total_s = 0.0
        event.register("numba:compile", Listener())

    def _started(self) -> None:
        with self._lock:
            if self._depth == 0:
                self._since = time.perf_counter()
            self._depth += 1

    def _ended(self) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self._total_s += time.perf_counter() - self._since

    def seconds(self) -> float:
        with self._lock:
            return self._total_s + (time.perf_counter() - self._since if self._depth else 0.0)


_compile_clock: _CompileClock | None = None
_compile_clock_lock = threading.Lock()


def compile_s() -> float:
    """Seconds this process has spent compiling numba kernels since the first call
    (a difference of two calls is the compilation between them, on any thread: a
    thread waiting for numba's compiler lock waits for that compilation)."""
    global _compile_clock
    if _compile_clock is None:
        with _compile_clock_lock:
            if _compile_clock is None:
                _compile_clock = _CompileClock()
    return _compile_clock.seconds()


@dataclass
class _Step:
    """The running step: where its clock, the wall time and the compile time started."""

    name: str
    limit_s: float
    clock: object
    clock_start: float
    wall_start: float
    compile_start: float


class SequenceControl:
    def __init__(self):
        self._abort = threading.Event()
        self._running = threading.Event()
        self._running.set()
        self.abort_reason = "aborted by the operator"
        self._deadline: _Step | None = None
        # called at every checkpoint on the sequence's thread (e.g. the application showing the
        # positions while axes move); it rate-limits itself, and its device errors are the sequence's
        # to meet, not the observer's
        self.observer = None

    # -- the operator's side ------------------------------------------------
    def pause(self) -> None:
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    def abort(self, reason: str = "aborted by the operator") -> None:
        self.abort_reason = reason
        self._abort.set()
        self._running.set()

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    @property
    def aborted(self) -> bool:
        return self._abort.is_set()

    def reset(self) -> None:
        """Ready for the next sequence."""
        self._abort.clear()
        self._running.set()
        self._deadline = None

    # -- the sequence's side ------------------------------------------------
    def start_step(self, name: str, timeout_s: float, clock) -> None:
        """A step begins: it must end within ``timeout_s`` of clock time plus
        computation (on a virtual clock, the wall time spent is added), not
        counting the time spent compiling kernels."""
        self._deadline = _Step(name, timeout_s, clock, clock.now(), time.perf_counter(), compile_s())

    def end_step(self) -> None:
        self._deadline = None

    def extend_step(self, seconds: float) -> None:
        """The running step may take ``seconds`` longer (a force test inside it: its own limits end it)."""
        step = self._deadline
        if step is not None:
            self._deadline = replace(step, limit_s=step.limit_s + float(seconds))

    def step_elapsed_s(self) -> float:
        """The running step's time so far (0 between steps), compilation not counted."""
        step = self._deadline
        if step is None:
            return 0.0
        elapsed = step.clock.now() - step.clock_start
        if is_virtual(step.clock):
            elapsed += time.perf_counter() - step.wall_start
        return max(0.0, elapsed - (compile_s() - step.compile_start))

    def checkpoint(self) -> None:
        if self._abort.is_set():
            raise Aborted(self.abort_reason)
        if self.observer is not None:
            try:
                self.observer()
            except FibrobotError:
                pass
        if not self._running.is_set():
            step = self._deadline
            paused_wall, paused_compile = time.perf_counter(), compile_s()
            paused_clock = None if step is None else step.clock.now()
            while not self._running.wait(0.05):
                pass
            if self._abort.is_set():
                raise Aborted(self.abort_reason)
            if step is not None:  # time spent paused does not count against the step
                step.clock_start += step.clock.now() - paused_clock
                step.wall_start += time.perf_counter() - paused_wall
                step.compile_start += compile_s() - paused_compile  # nor twice what compiled meanwhile
        step = self._deadline
        if step is not None and self.step_elapsed_s() > step.limit_s:
            raise StepTimeout(f"step '{step.name}' took longer than its {step.limit_s:g} s")
