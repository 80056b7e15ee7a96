"""pyserial URL handler ``ledsim://NAME``: an in-process line to a simulated
LED controller registered with :func:`register` (the real light driver opens
it like a serial port).  A command is handed to the controller when its
``\\n`` arrives; a read with nothing to read waits for the line's timeout (on
a virtual clock in simulated time, as ``mcssim://`` does)."""

from __future__ import annotations

from serial.serialutil import PortNotOpenError

from fibrobot_core.sim.inprocess_serial import InProcessSerial, Registry

_REGISTRY = Registry("ledsim")
register = _REGISTRY.register
unregister = _REGISTRY.unregister
registered = _REGISTRY.registered


class Serial(InProcessSerial):
    registry = _REGISTRY

    @property
    def in_waiting(self):
        return len(self._buffer)

    def reset_input_buffer(self):
        self._buffer.clear()

    def write(self, data):
        if not self.is_open:
            raise PortNotOpenError()
        self._pending += bytes(data)
        while b"\n" in self._pending:
            line, _, rest = bytes(self._pending).partition(b"\n")
            self._pending = bytearray(rest)
            self._buffer += self._sim.handle(line + b"\n")
        return len(data)

    def read(self, size=1):
        if not self.is_open:
            raise PortNotOpenError()
        if not self._buffer:
            clock = self._sim.clock
            if self._timeout and clock is not None:
                clock.sleep(self._timeout)  # nothing will come (replies are made at write time): the timeout passes
            return b""
        out = bytes(self._buffer[:size])
        del self._buffer[:size]
        return out
