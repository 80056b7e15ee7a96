"""Pause, resume and abort of a running sequence, from any thread.

The sequence calls :meth:`SequenceControl.checkpoint` between its steps and
at every poll of a moving axis: an abort raises :class:`Aborted` there at
once, a pause holds the sequence there until resumed (or aborted), and a
step that has overrun its time raises :class:`StepTimeout`.  Stop-all does
not go through here: it goes straight to the controllers
(:meth:`~fibrobot_core.hardware.rig.Rig.stop_all`), ahead of anything queued.
"""

from __future__ import annotations

import threading
import time

from fibrobot_core.clock import is_virtual
from fibrobot_core.errors import FibrobotError


class Aborted(FibrobotError):
    """The operator aborted the sequence."""


class StepTimeout(FibrobotError):
    """A step took longer than its time allows."""


class SequenceControl:
    def __init__(self):
        self._abort = threading.Event()
        self._running = threading.Event()
        self._running.set()
        self.abort_reason = "aborted by the operator"
        self._deadline: tuple | None = None  # (clock, clock start, wall start, step name, limit s)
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
        computation (on a virtual clock, the wall time spent is added)."""
        self._deadline = (clock, clock.now(), time.perf_counter(), name, timeout_s)

    def step_elapsed_s(self) -> float:
        if self._deadline is None:
            return 0.0
        clock, t0, w0, _name, _limit = self._deadline
        elapsed = clock.now() - t0
        return elapsed + (time.perf_counter() - w0 if is_virtual(clock) else 0.0)

    def checkpoint(self) -> None:
        if self._abort.is_set():
            raise Aborted(self.abort_reason)
        if self.observer is not None:
            try:
                self.observer()
            except FibrobotError:
                pass
        if not self._running.is_set():
            paused_wall = time.perf_counter()
            paused_clock = None if self._deadline is None else self._deadline[0].now()
            while not self._running.wait(0.05):
                pass
            if self._abort.is_set():
                raise Aborted(self.abort_reason)
            if self._deadline is not None:  # time spent paused does not count against the step
                clock, t0, w0, name, limit = self._deadline
                self._deadline = (clock, t0 + (clock.now() - paused_clock), w0 + (time.perf_counter() - paused_wall),
                                  name, limit)
        if self._deadline is not None:
            _clock, _t0, _w0, name, limit = self._deadline
            if self.step_elapsed_s() > limit:
                raise StepTimeout(f"step '{name}' took longer than its {limit:g} s")
