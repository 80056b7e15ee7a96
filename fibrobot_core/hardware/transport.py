"""A line-oriented serial connection: one owner of the line across each write + read.

Opened with ``serial.serial_for_url``, so a COM port, ``/dev/tty*``,
``socket://host:5000`` and any URL a package has registered with pyserial
(the simulator's ``mcssim://NAME``) all work: the driver knows only the URL.
"""

from __future__ import annotations

import contextlib
import threading
import time

import serial

from fibrobot_core.errors import CommTimeout, Disconnected


class LineTransport:
    def __init__(self, url: str, *, baudrate: int = 115200, timeout_s: float = 1.0):
        self.url = url
        self.baudrate = baudrate
        self.timeout_s = timeout_s
        # one exchange on the line at a time; urgent ones (stop) go first
        self._gate = threading.Condition()
        self._busy = False
        self._urgent_waiting = 0
        try:
            self._port = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout_s)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise Disconnected(f"cannot open {url}: {exc}") from exc
        sock = getattr(self._port, "_socket", None)  # socket:// (the MCS Ethernet interface)
        if sock is not None:
            import socket

            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    @contextlib.contextmanager
    def _line(self, urgent: bool = False):
        """Own the line for one write + read: urgent owners go ahead of every
        ordinary one waiting (a stop is never queued behind polls)."""
        with self._gate:
            if urgent:
                self._urgent_waiting += 1
            while self._busy or (not urgent and self._urgent_waiting):
                self._gate.wait()
            self._busy = True
            if urgent:
                self._urgent_waiting -= 1
        try:
            yield
        finally:
            with self._gate:
                self._busy = False
                self._gate.notify_all()

    def close(self) -> None:
        with self._line(urgent=True):
            try:
                self._port.close()
            except Exception:  # noqa: BLE001 - closing a broken port must not raise
                pass

    def drain(self, seconds: float = 0.05) -> bytes:
        """Read and discard whatever the device has sent (terminal-server junk)."""
        with self._line():
            deadline = time.monotonic() + seconds
            junk = b""
            try:
                self._port.reset_input_buffer()
                while time.monotonic() < deadline:
                    chunk = self._port.read(self._port.in_waiting or 1)
                    if not chunk:
                        break
                    junk += chunk
            except Exception as exc:  # noqa: BLE001
                raise Disconnected(f"{self.url}: {exc}") from exc
            return junk

    def query_many(self, commands: list[bytes], *, urgent: bool = False) -> list[bytes]:
        """Send the commands in one write, read one reply line each.

        An ``urgent`` exchange (stop) takes the line as soon as the exchange
        in progress ends, ahead of every ordinary one waiting.
        """
        with self._line(urgent):
            try:
                self._port.reset_input_buffer()
                self._port.write(b"".join(commands))
                replies = []
                for cmd in commands:
                    line = self._port.read_until(b"\n")
                    if not line.endswith(b"\n"):
                        raise CommTimeout(
                            f"{self.url}: no reply to {cmd.strip().decode(errors='replace')!r} "
                            f"within {self.timeout_s:g} s"
                        )
                    replies.append(line)
                return replies
            except (serial.SerialException, OSError) as exc:
                raise Disconnected(f"{self.url}: {exc}") from exc

    def query_if_idle(self, command: bytes) -> bytes | None:
        """One exchange if nobody owns the line or waits for it (a heartbeat); None when busy."""
        with self._gate:
            if self._busy or self._urgent_waiting:
                return None
            self._busy = True
        try:
            self._port.reset_input_buffer()
            self._port.write(command)
            line = self._port.read_until(b"\n")
            if not line.endswith(b"\n"):
                raise CommTimeout(f"{self.url}: no reply to {command.strip().decode(errors='replace')!r} "
                                  f"within {self.timeout_s:g} s")
            return line
        except (serial.SerialException, OSError) as exc:
            raise Disconnected(f"{self.url}: {exc}") from exc
        finally:
            with self._gate:
                self._busy = False
                self._gate.notify_all()

    def query(self, command: bytes, *, urgent: bool = False) -> bytes:
        return self.query_many([command], urgent=urgent)[0]
