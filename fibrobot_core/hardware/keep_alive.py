"""The host's heartbeat for the MCS keep-alive watchdog.

``K<ms>`` makes the controller stop every positioner when no command has
arrived for that long (HARDWARE.md), so that a host that dies or hangs mid-move
does not leave the axes driving.  A live host must then never be silent that
long: :class:`Heartbeat` sends a harmless query (``GNC``) every quarter of the
watchdog's time on the rig's clock -- wall time on a real rig; on the
simulated rig's virtual clock, at each moment a sleep passes, so that a long
simulated wait is not taken for a dead host.  A line busy with another
exchange is not silent: the beat is skipped.
"""

from __future__ import annotations

from fibrobot_core.errors import DeviceError


class Heartbeat:
    def __init__(self, controller, clock, keep_alive_ms: int):
        self.controller = controller
        self.period_s = keep_alive_ms / 4000.0
        self.beats = 0
        self.failures = 0
        self._cancel = clock.every(self.period_s, self.beat) if keep_alive_ms else None

    def beat(self) -> None:
        try:
            if self.controller.beat():
                self.beats += 1
        except DeviceError:
            self.failures += 1  # a lost line is met, and reported, by the next real exchange

    def stop(self) -> None:
        """No more beats (the controller's watchdog then stops the axes after its time)."""
        if self._cancel is not None:
            self._cancel()
            self._cancel = None
