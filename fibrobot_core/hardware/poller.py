"""One worker thread per controller: polls status and positions, reconnects.

The worker owns the polling of its controller's line (commands from other
threads share the line through the transport, stops going first).  It polls
every ``moving_interval_s`` while any channel moves and ``idle_interval_s``
otherwise, emits each snapshot, and when the line is lost it marks the
controller disconnected and reconnects with a backoff (0.5 s doubling to
5 s), re-reading the state and reporting channels that lost their reference
(a power cycle) so that nothing moves absolutely until they are referenced.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from psygnal import Signal

from fibrobot_core.errors import DeviceError, Disconnected
from fibrobot_core.hardware.mcs import ChannelState, McsController


class ControllerWorker:
    states = Signal(list)  # list[ChannelState], one snapshot
    connection_changed = Signal(bool)
    error = Signal(str)

    def __init__(self, name: str, controller: McsController, *, moving_interval_s: float = 0.05,
                 idle_interval_s: float = 0.5, backoff_s: tuple[float, float] = (0.5, 5.0),
                 wait: Callable[[threading.Event, float], bool] | None = None):
        self.name = name
        self.controller = controller
        self.moving_interval_s = moving_interval_s
        self.idle_interval_s = idle_interval_s
        self.backoff_s = backoff_s
        self.connected = True
        self.needs_reference: list[int] = []
        self._stop = threading.Event()
        self._wait = wait or (lambda event, seconds: event.wait(seconds))
        self._thread = threading.Thread(target=self._run, name=f"poll-{name}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        self._thread.join(timeout_s)

    def _run(self) -> None:
        channels = list(range(self.controller.n_channels))
        delay = self.backoff_s[0]
        while not self._stop.is_set():
            if not self.connected:
                try:
                    lost = self.controller.reconnect()
                except DeviceError as exc:
                    self.error.emit(f"{self.name}: reconnect failed ({exc}); next try in {delay:.1f} s")
                    if self._wait(self._stop, delay):
                        return
                    delay = min(2 * delay, self.backoff_s[1])
                    continue
                self.connected, delay = True, self.backoff_s[0]
                self.connection_changed.emit(True)
                if lost:
                    self.needs_reference = lost
                    self.error.emit(f"{self.name}: channels {lost} lost their reference (power cycle?); "
                                    "find the reference marks before moving them")
                channels = list(range(self.controller.n_channels))
            try:
                snapshot: list[ChannelState] = self.controller.poll(channels)
            except Disconnected as exc:
                self.connected = False
                self.connection_changed.emit(False)
                self.error.emit(f"{self.name}: connection lost ({exc}); positions are stale, reconnecting")
                continue
            except DeviceError as exc:
                self.error.emit(f"{self.name}: poll failed ({exc})")
                if self._wait(self._stop, self.idle_interval_s):
                    return
                continue
            self.states.emit(snapshot)
            interval = self.moving_interval_s if any(s.moving for s in snapshot) else self.idle_interval_s
            if self._wait(self._stop, interval):
                return
