"""A light on a serial ASCII LED controller, its commands templates from the
rig profile (``[lights.*]`` with ``driver = "serial-ascii"``).

Most LED drivers speak such a line protocol: Thorlabs' DC4100 takes
``bp <channel> <percent>`` to set a channel's brightness, answers
``bp? <channel>`` with the percent, switches the LED with ``o <channel>
1|0`` and reports its last error to ``e?`` (Micro-Manager's ThorlabsDCxxxx
adapter, docs/hardware.md#lights).  A set is: the set command, the on/off
command where the device has one, its error query where it has one, then the
read-back where it can be asked, compared with what was sent.  Every problem
is one :class:`~fibrobot_core.errors.DeviceError` line naming the light, the
command and what to check.
"""

from __future__ import annotations

import math
import threading

import serial

from fibrobot_core.errors import CommTimeout, DeviceError, Disconnected, ProtocolError
from fibrobot_core.hardware.lights import Light
from fibrobot_core.hardware.profile_lights import SerialLightSpec, compile_pattern

ENDINGS_SHOWN = {"\r\n": "\\r\\n", "\n": "\\n", "\r": "\\r"}


class AsciiLine:
    """One serial port of an LED controller: a command line out, a reply line back (each ending in
    ``line_ending``), one exchange at a time (the lights on its channels share it)."""

    def __init__(self, url: str, *, baudrate: int, timeout_s: float, line_ending: str):
        self.url, self.baudrate, self.timeout_s = url, baudrate, timeout_s
        self.ending = line_ending.encode("ascii")
        self._lock = threading.Lock()
        try:
            self._port = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout_s)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise Disconnected(f"cannot open the LED controller's port {url}: {exc}: check the port name "
                               "and that no other program has it open") from exc

    def exchange(self, command: str, *, reply: bool, who: str) -> str | None:
        """Send ``command``; with ``reply``, its reply line (stripped), else None."""
        with self._lock:
            try:
                self._port.reset_input_buffer()  # nothing left over from an earlier exchange is read as a reply
                self._port.write(command.encode("ascii") + self.ending)
                if not reply:
                    return None
                raw = self._port.read_until(self.ending)
            except (serial.SerialException, OSError) as exc:
                raise Disconnected(f"{who}: the LED controller on {self.url} is lost ({exc}): check its cable and "
                                   "power, then reconnect") from exc
        if not raw.endswith(self.ending):
            got = f" (it sent {raw!r} without a line ending)" if raw else ""
            raise CommTimeout(f"{who}: the LED controller on {self.url} did not answer {command!r} within "
                              f"{self.timeout_s:g} s{got}: check that it is on, its cable, and the profile's "
                              f"baudrate ({self.baudrate}) and line_ending ({ENDINGS_SHOWN.get(self.ending.decode())})")
        try:
            return raw[: -len(self.ending)].decode("ascii").strip()
        except UnicodeDecodeError:
            raise ProtocolError(f"{who}: the LED controller on {self.url} answered {command!r} with garbled "
                                f"bytes {raw!r}: check the profile's baudrate ({self.baudrate})") from None

    def close(self) -> None:
        with self._lock:
            try:
                self._port.close()
            except Exception:  # noqa: BLE001 - closing a broken port must not raise
                pass


class SerialAsciiLight(Light):
    """A channel of a serial LED controller: percent -> the device's level ``0 .. level_max`` in
    ``level_step`` steps, sent with the profile's ``set`` template."""

    driver = "serial-ascii"

    def __init__(self, spec: SerialLightSpec, line: AsciiLine):
        super().__init__(spec.name)
        self.spec, self.line = spec, line
        self.readback = bool(spec.get)
        self._reply = compile_pattern(spec.reply, spec.channel)
        self._ack = compile_pattern(spec.ack, spec.channel) if spec.ack else None
        self._no_error = compile_pattern(spec.no_error, spec.channel) if spec.no_error else None
        self._read = None  # the last read-back (percent)

    def start(self) -> None:
        """The profile's ``init`` commands (e.g. the controller's brightness mode), once at opening."""
        for command in self.spec.init:
            self._command(self._fill(command))

    def level_of(self, percent: float) -> float | int:
        """The device's level for ``percent``: the nearest step; whole when the steps and scale are."""
        spec = self.spec
        level = round(percent / 100.0 * spec.level_max / spec.level_step) * spec.level_step
        level = min(level, spec.level_max)
        whole = float(spec.level_step).is_integer() and float(spec.level_max).is_integer()
        return int(round(level)) if whole else round(level, 9)

    def _fill(self, template: str, level=None) -> str:
        return template.format(channel=self.spec.channel, level=level)

    def _do_set(self, percent: float) -> None:
        spec = self.spec
        level = self.level_of(percent)
        self._command(self._fill(spec.set, level))
        switch = spec.on if percent > 0 else spec.off
        if switch:
            self._command(self._fill(switch))
        if not self.readback:
            return
        got = self.read_level()
        if not math.isclose(got, level, abs_tol=spec.level_step / 2 + 1e-9 * spec.level_max):
            raise DeviceError(f"{self.name}: set to {percent:g} % (level {level} of {spec.level_max:g}), the LED "
                              f"controller on {self.line.url} reads back {got:g}: it did not take the level; check "
                              "the profile's level_max and level_step against the controller's scale, and its mode")
        self._read = 100.0 * got / spec.level_max

    def _command(self, command: str) -> None:
        """A command that sets something: its acknowledgement, if the device sends one, and its error query."""
        answer = self.line.exchange(command, reply=self._ack is not None, who=self.name)
        if self._ack is not None and not self._ack.fullmatch(answer):
            raise ProtocolError(f"{self.name}: the LED controller on {self.line.url} answered {answer!r} to "
                                f"{command!r}, not the profile's ack {self.spec.ack!r}")
        self._check_error(command)

    def _check_error(self, command: str) -> None:
        if not self.spec.error_query:
            return
        answer = self.line.exchange(self._fill(self.spec.error_query), reply=True, who=self.name)
        if not self._no_error.fullmatch(answer):
            raise DeviceError(f"{self.name}: the LED controller on {self.line.url} reports {answer!r} after "
                              f"{command!r}: check the command templates and channel in the profile against its "
                              "manual")

    def read_level(self) -> float:
        """The level the controller reports (its scale), through ``get`` and ``reply``."""
        command = self._fill(self.spec.get)
        answer = self.line.exchange(command, reply=True, who=self.name)
        match = self._reply.fullmatch(answer)
        try:
            value = float(match["level"]) if match else math.nan
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise ProtocolError(f"{self.name}: the LED controller on {self.line.url} answered {answer!r} to "
                                f"{command!r}, which the profile's reply pattern {self.spec.reply!r} does not "
                                "read as a level: check the pattern, or the line (garbled?)")
        return value

    def read_percent(self) -> float | None:
        return 100.0 * self.read_level() / self.spec.level_max if self.readback else None

    def describe(self) -> str:
        where = f"serial-ascii on {self.line.url}, channel {self.spec.channel}"
        if not self.readback:
            return f"{self.name}: {where}: {self.intensity_percent:g} % (no read-back: the profile has no get)"
        return f"{self.name}: {where}: {self.intensity_percent:g} %, read back {self.read_percent():g} %"

    def close(self) -> None:
        self.line.close()  # (the lights sharing it close it too: closing twice is harmless)
