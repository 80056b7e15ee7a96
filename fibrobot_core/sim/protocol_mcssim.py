"""pyserial URL handler ``mcssim://NAME[?baud=B]``: an in-process line to a
simulated MCS unit registered under NAME with :func:`register`.  pyserial
finds it once ``fibrobot_core.sim`` is in ``serial.protocol_handler_packages``
(:func:`register` adds it: the driver knows only the URL).

With ``baud=B`` the line behaves like an RS-232 link at B baud, 8N1 (10 bits
a byte), in wall time: a command reaches the controller when its last byte
has been sent, and the replies come back one after the other at the line's
byte rate (full duplex, as a serial cable is).

Faults can be set on the URL too (they apply to the simulator):
``latency=S``, ``drop=P``, ``garble=P``, ``error=P`` (probabilities per
command), ``disconnect_after=N`` (dead for good), ``disconnect_every=N`` (the
line drops every N commands; reopening it works), ``seed=K``; e.g.
``mcssim://u0?drop=0.05&garble=0.01``."""

from __future__ import annotations

import threading
import time

from serial.serialutil import PortNotOpenError, SerialException

from fibrobot_core.clock import is_virtual
from fibrobot_core.sim.inprocess_serial import InProcessSerial, Registry
from fibrobot_core.sim.mcs_simulator import Faults, SimDisconnected

_REGISTRY = Registry("mcssim")
register = _REGISTRY.register
unregister = _REGISTRY.unregister
registered = _REGISTRY.registered
FAULT_OPTIONS = {"latency": "latency_s", "drop": "drop_reply", "garble": "garble", "error": "error_reply",
                 "disconnect_after": "disconnect_after", "disconnect_every": "disconnect_every", "seed": "seed"}


class Serial(InProcessSerial):
    """Written lines are handled at once; replies wait in an input buffer
    (or, with a baud rate, arrive when the line has carried them)."""

    registry = _REGISTRY

    def _setup(self, query):
        self._cv = threading.Condition()
        self._dead = False
        self._byte_s = 10.0 / float(query["baud"][0]) if "baud" in query else 0.0
        self._out_free = 0.0  # when the host -> controller direction is free again
        self._in_free = 0.0  # ... and controller -> host
        self._arrivals: list[tuple[float, bytes]] = []  # replies in flight: (time fully received, bytes)
        unknown = set(query) - set(FAULT_OPTIONS) - {"baud"}
        if unknown:
            raise SerialException(f"unknown mcssim:// option {sorted(unknown)[0]!r}; known: baud, "
                                  + ", ".join(FAULT_OPTIONS))
        if set(query) & set(FAULT_OPTIONS):
            kwargs = {}
            for key, field_name in FAULT_OPTIONS.items():
                if key in query:
                    raw = query[key][0]
                    counted = field_name in ("disconnect_after", "disconnect_every", "seed")
                    kwargs[field_name] = int(raw) if counted else float(raw)
            self._sim.faults = Faults(**kwargs)

    @property
    def in_waiting(self):
        with self._cv:
            self._deliver()
            return len(self._buffer)

    def reset_input_buffer(self):
        with self._cv:
            self._deliver()
            self._buffer.clear()

    def write(self, data):
        if not self.is_open:
            raise PortNotOpenError()
        if self._dead:
            raise SerialException("device reports readiness to read but returned no data (device disconnected?)")
        self._pending += bytes(data)
        now = time.monotonic()
        while b"\n" in self._pending:
            line, _, rest = bytes(self._pending).partition(b"\n")
            self._pending = bytearray(rest)
            sent_at = max(now, self._out_free) + (len(line) + 1) * self._byte_s
            try:
                reply = self._sim.handle(line + b"\n")
            except SimDisconnected:
                self._dead = True
                raise SerialException("device reports readiness to read but returned no data "
                                      "(device disconnected?)") from None
            self._out_free = sent_at
            if reply:
                with self._cv:
                    if self._byte_s:
                        self._in_free = max(sent_at, self._in_free) + len(reply) * self._byte_s
                        self._arrivals.append((self._in_free, reply))
                    else:
                        self._buffer += reply
                    self._cv.notify_all()
        return len(data)

    def _deliver(self) -> float | None:
        """Move the replies that have fully arrived into the buffer; returns
        when the next one will (None: nothing in flight)."""
        now = time.monotonic()
        while self._arrivals and self._arrivals[0][0] <= now:
            self._buffer += self._arrivals.pop(0)[1]
        return self._arrivals[0][0] if self._arrivals else None

    def read(self, size=1):
        if not self.is_open:
            raise PortNotOpenError()
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        with self._cv:
            while True:
                next_arrival = self._deliver()
                if self._buffer:
                    break
                if self._dead:
                    raise SerialException("device disconnected")
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return b""
                if next_arrival is None and self._timeout is not None and is_virtual(self._sim.clock):
                    # nothing in flight will ever arrive (replies are made at write time): on a
                    # virtual clock the read timeout passes in simulated time, not wall time
                    self._sim.clock.sleep(self._timeout)
                    return b""
                wait = remaining if remaining is not None else 0.1
                if next_arrival is not None:
                    wait = min(wait, max(0.0, next_arrival - time.monotonic()))
                self._cv.wait(wait)
            out = bytes(self._buffer[:size])
            del self._buffer[:size]
            return out
