"""pyserial URL handler ``navsim://NAME``: an in-process line to a simulated
Navitar controller registered with :func:`register`."""

from __future__ import annotations

import threading
import urllib.parse

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

_REGISTRY: dict[str, object] = {}
_LOCK = threading.Lock()


def register(name: str, simulator) -> str:
    with _LOCK:
        _REGISTRY[name] = simulator
    return f"navsim://{name}"


def unregister(name: str) -> None:
    with _LOCK:
        _REGISTRY.pop(name, None)


class Serial(SerialBase):
    def open(self):
        name = urllib.parse.urlsplit(self.portstr).netloc
        with _LOCK:
            self._sim = _REGISTRY.get(name)
        if self._sim is None:
            raise SerialException(f"no Navitar simulator registered as {name!r}")
        self._buffer = bytearray()
        self._pending = bytearray()
        self.is_open = True

    def close(self):
        self.is_open = False

    def _reconfigure_port(self):
        pass

    @property
    def in_waiting(self):
        return len(self._buffer)

    def reset_input_buffer(self):
        self._buffer.clear()

    def reset_output_buffer(self):
        pass

    def write(self, data):
        if not self.is_open:
            raise PortNotOpenError()
        self._pending += bytes(data)
        while len(self._pending) >= 7:
            frame, self._pending = bytes(self._pending[:7]), self._pending[7:]
            reply = self._sim.handle(frame)
            if reply:
                self._buffer += reply
        return len(data)

    def read(self, size=1):
        if not self.is_open:
            raise PortNotOpenError()
        out = bytes(self._buffer[:size])
        del self._buffer[:size]
        return out
