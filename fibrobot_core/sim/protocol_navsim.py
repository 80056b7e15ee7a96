"""pyserial URL handler ``navsim://NAME``: an in-process line to a simulated
Navitar controller registered with :func:`register`."""

from __future__ import annotations

from serial.serialutil import PortNotOpenError

from fibrobot_core.sim.inprocess_serial import InProcessSerial, Registry

_REGISTRY = Registry("navsim")
register = _REGISTRY.register
unregister = _REGISTRY.unregister
registered = _REGISTRY.registered


class Serial(InProcessSerial):
    registry = _REGISTRY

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
