"""Clocks shared by devices, procedures and the simulator.

The real clock is wall time.  The virtual clock advances only when someone
sleeps on it, so simulated motion at real stage speeds costs no wall time in
tests and batch runs while simulated time is still accounted.
"""

from __future__ import annotations

import threading
import time


class RealClock:
    virtual = False
    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)


class VirtualClock:
    """Simulated time.  Paced (``pace()``), it follows the wall clock from the simulated time
    reached: the operator application prepares the simulated rig (a first start's calibration,
    minutes of simulated motion) unpaced, then paces it, so motion takes as long as on a rig while
    an operator watches and the window shares the machine as it would with a rig."""

    virtual = True  # time passes only in sleeps (False once paced)

    def __init__(self, start_s: float = 0.0):
        self._t = float(start_s)
        self._lock = threading.Lock()
        self._paced_at: float | None = None  # time.monotonic() when paced

    @property
    def paced(self) -> bool:
        return self._paced_at is not None

    def pace(self) -> None:
        with self._lock:
            if self._paced_at is None:
                self._paced_at = time.monotonic()
                self.virtual = False

    def unpace(self) -> None:
        """Back to simulated time only (from the time reached), e.g. while the simulated rig
        calibrates a manipulator the operator did not watch."""
        with self._lock:
            if self._paced_at is not None:
                self._t += time.monotonic() - self._paced_at
                self._paced_at = None
                self.virtual = True

    def now(self) -> float:
        with self._lock:
            if self._paced_at is not None:
                return self._t + time.monotonic() - self._paced_at
            return self._t

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            if self._paced_at is not None:
                time.sleep(seconds)
                return
            with self._lock:
                self._t += seconds


def is_virtual(clock) -> bool:
    """Time passes only when someone sleeps on it (a virtual clock not paced): computation costs
    it nothing, so the wall time spent computing is added where durations are accounted."""
    return bool(getattr(clock, "virtual", False))
