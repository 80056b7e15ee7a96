"""The one stop: STOP ALL (the GUI's button and Esc, the CLI's Ctrl-C) as a latch.

:meth:`StopLatch.trip` may be called from any thread at any moment, also
before the rig is open: it aborts the procedure's control at once (every
checkpoint then raises), stops every axis of the rig if one is attached
(and stops it as soon as one is, when the stop came during the opening), and
stays set until the operator resumes.  Nothing a stopped procedure does
clears it: procedures begin by checking it (:meth:`check`), and only
:meth:`clear` (Resume) lets the rig move again.
"""

from __future__ import annotations

import threading
import time

from fibrobot_core.automation.control import Aborted, SequenceControl


class Stopped(Aborted):
    """STOP ALL was pressed: nothing moves until the operator resumes."""


class StopLatch:
    def __init__(self, control: SequenceControl | None = None):
        self.control = control or SequenceControl()
        self._set = threading.Event()
        self._lock = threading.Lock()
        self._rig = None
        self.reason = ""
        self.tripped_at: float | None = None  # monotonic time of the last trip
        self.listeners: list = []  # fn(reason, problems), called on the tripping thread

    def attach(self, rig) -> list[str]:
        """The rig whose axes a trip stops; stopped at once if the stop came first (the opening)."""
        with self._lock:
            self._rig = rig
            tripped = self._set.is_set()
        rig.set_motion_guard(self.check)  # refused at the driver's edge while stopped (the safe state excepted)
        return rig.stop_all() if tripped else []

    def detach(self) -> None:
        with self._lock:
            rig, self._rig = self._rig, None
        if rig is not None:
            rig.set_motion_guard(None)

    def trip(self, reason: str = "STOP ALL pressed") -> list[str]:
        """At once: the procedure aborted, every axis stopped (ahead of anything queued), latched.
        Returns the problems met while stopping (one line each)."""
        with self._lock:
            self.reason = reason
            self.tripped_at = time.monotonic()
            self._set.set()
            rig = self._rig
        self.control.abort(reason)
        problems = ["the rig is not open yet: it is stopped as soon as it is"] if rig is None else rig.stop_all()
        for fn in list(self.listeners):
            fn(reason, problems)
        return problems

    def is_set(self) -> bool:
        return self._set.is_set()

    def check(self) -> None:
        """Raise :class:`Stopped` while the stop holds."""
        if self._set.is_set():
            raise Stopped(f"stopped ({self.reason}): nothing moves until you resume")

    def begin(self) -> None:
        """A new procedure at the operator's request: refused while stopped; a previous Abort is spent
        (the stop is not: it is checked again after the reset, so one that came between counts)."""
        self.check()
        self.control.reset()
        self.check()

    def clear(self) -> bool:
        """The operator's Resume; returns whether there was a stop to clear."""
        with self._lock:
            was = self._set.is_set()
            self._set.clear()
        if was:
            self.control.reset()
        return was
