"""Clocks shared by devices, procedures and the simulator.

The real clock is wall time.  The virtual clock advances only when someone
sleeps on it, so simulated motion at real stage speeds costs no wall time in
tests and batch runs while simulated time is still accounted.
"""

from __future__ import annotations

import threading
import time


def _wall_ticker(period_s: float, fn, clock) -> threading.Event:
    """Call ``fn()`` every ``period_s`` of wall time on a daemon thread while ``clock`` is not
    virtual (a real clock, or a virtual one paced); set the returned event to end it."""
    done = threading.Event()

    def run() -> None:
        while not done.wait(period_s):
            if not getattr(clock, "virtual", False):
                fn()

    threading.Thread(target=run, name="clock-ticker", daemon=True).start()
    return done


class RealClock:
    virtual = False
    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)

    def every(self, period_s: float, fn):
        """Call ``fn()`` every ``period_s`` (a heartbeat); returns the function that ends it."""
        return _wall_ticker(period_s, fn, self).set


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
        self._tickers: list[list] = []  # [next due (simulated s), period, fn]

    def every(self, period_s: float, fn):
        """Call ``fn()`` every ``period_s`` of simulated time (a heartbeat): unpaced, at each moment
        a sleep passes (in the sleeping thread, so a long simulated wait is not a silence); paced,
        on a thread in wall time.  Returns the function that ends it."""
        ticker = [self.now() + period_s, float(period_s), fn]
        with self._lock:
            self._tickers.append(ticker)
        wall = _wall_ticker(period_s, fn, self)

        def cancel() -> None:
            wall.set()
            with self._lock:
                if ticker in self._tickers:
                    self._tickers.remove(ticker)
        return cancel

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
                end = self._t + seconds
                while True:
                    due = min((t for t in self._tickers if t[0] <= end), key=lambda t: t[0], default=None)
                    if due is None:
                        break
                    self._t = max(self._t, due[0])
                    due[0] += due[1]
                    self._lock.release()
                    try:
                        due[2]()
                    finally:
                        self._lock.acquire()
                self._t = max(self._t, end)


def is_virtual(clock) -> bool:
    """Time passes only when someone sleeps on it (a virtual clock not paced): computation costs
    it nothing, so the wall time spent computing is added where durations are accounted."""
    return bool(getattr(clock, "virtual", False))
