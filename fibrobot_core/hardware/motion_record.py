"""When what the cameras see last changed: the last motion command sent to any axis or the optics,
and the last move seen to end, on the rig's clock.  A frame a procedure decides on is exposed after
both (:func:`fibrobot_core.hardware.frame_sync.settled_views`): never during a move that was
commanded, nor before one was seen to end."""

from __future__ import annotations

import threading


class MotionRecord:
    def __init__(self, clock):
        self.clock = clock
        self.commanded_s = float("-inf")
        self.ended_s = float("-inf")
        self._lock = threading.Lock()

    def commanded(self) -> None:
        """A motion command was sent now."""
        with self._lock:
            self.commanded_s = self.clock.now()

    def ended(self) -> None:
        """A move was seen to end (arrived, stopped or timed out) now."""
        with self._lock:
            self.ended_s = self.clock.now()

    @property
    def settled_s(self) -> float:
        """The time a frame must be exposed after to show the rig at rest."""
        with self._lock:
            return max(self.commanded_s, self.ended_s)
