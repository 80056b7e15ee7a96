"""pyserial URL handler ``mcssim://NAME``: an in-process line to a simulated
MCS unit registered under NAME with :func:`register`.  pyserial finds it once
``fibrobot_core.sim`` is in ``serial.protocol_handler_packages`` (the
transport adds it for ``mcssim://`` URLs)."""

from __future__ import annotations

import threading
import time
import urllib.parse

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

_REGISTRY: dict[str, object] = {}
_REGISTRY_LOCK = threading.Lock()


def register(name: str, simulator) -> str:
    """Make ``simulator`` reachable as ``mcssim://name``; returns the URL."""
    with _REGISTRY_LOCK:
        _REGISTRY[name] = simulator
    return f"mcssim://{name}"


def unregister(name: str) -> None:
    with _REGISTRY_LOCK:
        _REGISTRY.pop(name, None)


class Serial(SerialBase):
    """A serial port whose far end is a simulator: written lines are handled
    at once, replies wait in an input buffer."""

    def open(self):
        if self._port is None:
            raise SerialException("port must be configured before it can be used")
        name = urllib.parse.urlsplit(self.portstr).netloc
        with _REGISTRY_LOCK:
            self._sim = _REGISTRY.get(name)
        if self._sim is None:
            raise SerialException(f"no simulator registered as {name!r}")
        self._buffer = bytearray()
        self._pending = bytearray()
        self._cv = threading.Condition()
        self._dead = False
        self.is_open = True

    def close(self):
        self.is_open = False

    def _reconfigure_port(self):
        pass

    @property
    def in_waiting(self):
        return len(self._buffer)

    def reset_input_buffer(self):
        with self._cv:
            self._buffer.clear()

    def reset_output_buffer(self):
        pass

    def write(self, data):
        from fibrobot_core.sim.mcs_simulator import SimDisconnected

        if not self.is_open:
            raise PortNotOpenError()
        if self._dead:
            raise SerialException("device reports readiness to read but returned no data (device disconnected?)")
        self._pending += bytes(data)
        while b"\n" in self._pending:
            line, _, rest = bytes(self._pending).partition(b"\n")
            self._pending = bytearray(rest)
            try:
                reply = self._sim.handle(line + b"\n")
            except SimDisconnected:
                self._dead = True
                raise SerialException("device reports readiness to read but returned no data "
                                      "(device disconnected?)") from None
            if reply:
                with self._cv:
                    self._buffer += reply
                    self._cv.notify_all()
        return len(data)

    def read(self, size=1):
        if not self.is_open:
            raise PortNotOpenError()
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        with self._cv:
            while len(self._buffer) == 0:
                if self._dead:
                    raise SerialException("device disconnected")
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return b""
                self._cv.wait(remaining if remaining is not None else 0.1)
            out = bytes(self._buffer[:size])
            del self._buffer[:size]
            return out
