"""What the in-process simulator lines (``mcssim://``, ``navsim://``) share:
a registry of simulators by name and the pyserial port skeleton.

Registering a simulator also registers this package's URL handlers
(``protocol_<scheme>`` modules) with pyserial, so that the real drivers,
which know only a URL and ``serial_for_url``, open the line like any port.
"""

from __future__ import annotations

import threading
import urllib.parse

import serial
from serial.serialutil import SerialBase, SerialException

HANDLER_PACKAGE = __name__.rpartition(".")[0]  # fibrobot_core.sim: holds protocol_mcssim, protocol_navsim


class Registry:
    """Simulators reachable as ``<scheme>://NAME``."""

    def __init__(self, scheme: str):
        self.scheme = scheme
        self._items: dict[str, object] = {}
        self._lock = threading.Lock()

    def register(self, name: str, simulator) -> str:
        """Make ``simulator`` reachable as ``<scheme>://name``; returns the URL."""
        with self._lock:
            if HANDLER_PACKAGE not in serial.protocol_handler_packages:
                serial.protocol_handler_packages.append(HANDLER_PACKAGE)
            self._items[name] = simulator
        return f"{self.scheme}://{name}"

    def unregister(self, name: str) -> None:
        with self._lock:
            self._items.pop(name, None)

    def registered(self, name: str) -> bool:
        return self.get(name) is not None

    def get(self, name: str):
        with self._lock:
            return self._items.get(name)


class InProcessSerial(SerialBase):
    """A serial port whose far end is a registered simulator; subclasses
    handle the bytes (``write``/``read``) and set ``registry``."""

    registry: Registry

    def open(self):
        if self._port is None:
            raise SerialException("port must be configured before it can be used")
        parts = urllib.parse.urlsplit(self.portstr)
        self._sim = self.registry.get(parts.netloc)
        if self._sim is None:
            raise SerialException(f"no simulator registered as {parts.netloc!r} for {self.registry.scheme}://")
        self._buffer = bytearray()
        self._pending = bytearray()
        self._setup(urllib.parse.parse_qs(parts.query))
        self.is_open = True

    def _setup(self, query: dict[str, list[str]]) -> None:
        """Read the URL's options (none by default)."""
        if query:
            raise SerialException(f"{self.registry.scheme}:// takes no options, got {sorted(query)}")

    def close(self):
        self.is_open = False

    def _reconfigure_port(self):
        pass

    def reset_output_buffer(self):
        pass

    @property
    def in_waiting(self):
        return len(self._buffer)

    def reset_input_buffer(self):
        self._buffer.clear()
