"""Navitar motorized zoom and focus: the 7-byte serial register protocol.

A frame is ``0xFF``, the register (bit 7 set for a write), a 4-byte
little-endian value (0 for a read) and a checksum that makes the 7 bytes sum
to 0 mod 256; the reply has the same layout (HARDWARE.md section 2b; 38400
baud 8N1).  Registers of motor 1 are 0x1_, of motor 2 0x2_.  Which motor is
the zoom is configurable (the public sources disagree).  A magnification
table maps zoom steps to the zoom factor and so to µm per pixel.

**Homing.**  The controller counts steps from wherever a motor stood when
it was powered up (the count reads 0 there); only homing (0 to the limit
register 0x_3: into the home sensor and off it, the count set to 0 at its
edge) makes the count a position.  The protocol has no "homed" flag, so
:meth:`NavitarController.home_at_start` takes a count of 0 as "not homed
since power-up" (``"auto"``: after a homing the motor also reads 0 until it
moves, and homing it again costs only coming off the sensor); ``"always"``
homes both motors, ``"never"`` trusts the counts.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import serial

from fibrobot_core.errors import CommTimeout, Disconnected, LimitError, ProtocolError

START = 0xFF
WRITE = 0x80
REG_PRODUCT_ID = 0x01
REG_TARGET, REG_INCREMENT, REG_POSITION, REG_LIMIT, REG_STATUS = 0x10, 0x11, 0x12, 0x13, 0x14
REG_MAX_STEPS = 0x1C
PRODUCT_ID = 0x4001
BAUDRATE = 38400
LIMIT_HOME, LIMIT_FAR, LIMIT_ABORT = 0, 1, 2  # what the limit register (0x_3) is written
STATUS_PHASE, STATUS_ON_HOME, STATUS_ON_LIMIT = 0xFF, 1 << 8, 1 << 9
HOMING_MODES = ("auto", "always", "never")
HOMING_POLL_S = 0.05

_log = logging.getLogger(__name__)


def checksum(frame6: bytes) -> int:
    return (-sum(frame6)) & 0xFF


def encode(register: int, value: int = 0, write: bool = False) -> bytes:
    if not 0 <= register <= 0x7F:
        raise ValueError(f"register 0x{register:02x} out of range")
    body = bytes([START, register | (WRITE if write else 0)]) + int(value).to_bytes(4, "little", signed=True)
    return body + bytes([checksum(body)])


def decode(frame: bytes) -> tuple[int, int]:
    """(register without the write bit, value) of a 7-byte frame."""
    if len(frame) != 7:
        raise ProtocolError(f"Navitar reply of {len(frame)} bytes, expected 7")
    if frame[0] != START:
        raise ProtocolError(f"Navitar reply does not start with 0xFF: {frame.hex()}")
    if sum(frame) & 0xFF:
        raise ProtocolError(f"Navitar reply with a bad checksum: {frame.hex()}")
    return frame[1] & 0x7F, int.from_bytes(frame[2:6], "little", signed=True)


@dataclass(frozen=True)
class MagnificationTable:
    """Zoom steps -> zoom factor, interpolated; µm per pixel from SPEC 8:
    18970 µm x 0.58 / zoom over 2452 pixels."""

    steps: tuple[int, ...]
    zoom: tuple[float, ...]
    image_width_um_at_058x: float = 18970.0
    image_width_px: int = 2452

    def zoom_at(self, steps: int) -> float:
        return float(np.interp(steps, self.steps, self.zoom))

    def steps_for(self, zoom: float) -> int:
        if not min(self.zoom) <= zoom <= max(self.zoom):
            raise LimitError(f"zoom {zoom:g}X is outside {min(self.zoom):g}X .. {max(self.zoom):g}X")
        return int(round(np.interp(zoom, self.zoom, self.steps)))

    def um_per_px(self, steps: int) -> float:
        return self.image_width_um_at_058x * 0.58 / self.zoom_at(steps) / self.image_width_px


#: A nominal 12x zoom table (0.58X .. 7.00X over the motor's range, assumed):
#: replace it with one measured on the rig.
NOMINAL_TABLE = MagnificationTable(
    steps=(0, 2000, 5000, 9000, 14000, 20000, 26000),
    zoom=(0.58, 0.8, 1.2, 2.0, 3.3, 5.0, 7.0),
)


class NavitarController:
    """Zoom and focus over one serial line (``serial_for_url``)."""

    def __init__(self, url: str, *, zoom_motor: int = 1, timeout_s: float = 0.5,
                 table: MagnificationTable = NOMINAL_TABLE):
        if zoom_motor not in (1, 2):
            raise ValueError("zoom_motor must be 1 or 2")
        self.zoom_motor, self.focus_motor = zoom_motor, 3 - zoom_motor
        self.table = table
        self._lock = threading.Lock()
        try:
            self._port = serial.serial_for_url(url, baudrate=BAUDRATE, timeout=timeout_s)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise Disconnected(f"cannot open {url}: {exc}") from exc
        self.url = url

    def close(self) -> None:
        self._port.close()

    def read_register(self, register: int) -> int:
        return self._exchange(encode(register), register)

    def write_register(self, register: int, value: int) -> int:
        return self._exchange(encode(register, value, write=True), register)

    def _exchange(self, frame: bytes, register: int) -> int:
        with self._lock:
            try:
                self._port.reset_input_buffer()
                self._port.write(frame)
                reply = self._port.read(7)
            except (serial.SerialException, OSError) as exc:
                raise Disconnected(f"{self.url}: {exc}") from exc
        if len(reply) < 7:
            raise CommTimeout(f"{self.url}: no reply from the Navitar controller to register 0x{register:02x}")
        reg, value = decode(reply)
        if reg != register:
            raise ProtocolError(f"Navitar replied for register 0x{reg:02x}, asked 0x{register:02x}")
        return value

    def product_id(self) -> int:
        return self.read_register(REG_PRODUCT_ID)

    def _reg(self, motor: int, base: int) -> int:
        return base + 0x10 * (motor - 1)

    def position(self, motor: int) -> int:
        return self.read_register(self._reg(motor, REG_POSITION))

    def move(self, motor: int, steps: int) -> None:
        limit = self.read_register(self._reg(motor, REG_MAX_STEPS))
        if not 0 <= steps <= limit:
            raise LimitError(f"Navitar motor {motor}: target {steps} steps is outside 0 .. {limit}")
        self.write_register(self._reg(motor, REG_TARGET), steps)

    def is_idle(self, motor: int) -> bool:
        return (self.read_register(self._reg(motor, REG_STATUS)) & STATUS_PHASE) == 0

    def motor_name(self, motor: int) -> str:
        return f"motor {motor} ({'zoom' if motor == self.zoom_motor else 'focus'})"

    def needs_homing(self, motor: int) -> bool:
        """The count reads 0, as at power-up: where the motor is is not known (see the module's note)."""
        return self.position(motor) == 0

    def home(self, motor: int) -> None:
        """Start homing ``motor`` (into its home sensor and off it; the count is 0 at its edge)."""
        self.write_register(self._reg(motor, REG_LIMIT), LIMIT_HOME)

    def abort(self, motor: int) -> None:
        self.write_register(self._reg(motor, REG_LIMIT), LIMIT_ABORT)

    def home_at_start(self, mode: str, *, clock, timeout_s: float,
                      say: Callable[[str], None] | None = None) -> list[int]:
        """Home the motors that need it (``mode``: auto, always or never; see the module's note), both
        at once, each said as it starts and ends; returns the motors homed.  A homing that has not
        ended within ``timeout_s`` is aborted (the motors stopped) and :class:`CommTimeout` raised."""
        if mode not in HOMING_MODES:
            raise ValueError(f"homing mode must be one of {', '.join(HOMING_MODES)}, got {mode!r}")
        say = say or _log.info
        if mode == "never":
            return []
        motors = [m for m in (self.zoom_motor, self.focus_motor) if mode == "always" or self.needs_homing(m)]
        for m in motors:
            say(f"Navitar: homing {self.motor_name(m)}" + (" (its count reads 0: position unknown since "
                                                            "power-up)" if mode == "auto" else ""))
            self.home(m)
        t0 = clock.now()
        waiting = list(motors)
        while waiting:
            for m in list(waiting):
                if self.is_idle(m):
                    waiting.remove(m)
                    at = self.position(m)
                    if at != 0:
                        raise ProtocolError(f"Navitar {self.motor_name(m)}: homing ended at step {at}, not 0: "
                                            "check the motor's home sensor")
                    say(f"Navitar: {self.motor_name(m)} homed in {clock.now() - t0:.1f} s")
            if waiting and clock.now() - t0 > timeout_s:
                for m in waiting:
                    self.abort(m)
                names = ", ".join(self.motor_name(m) for m in waiting)
                raise CommTimeout(f"the Navitar's {names} did not finish homing within {timeout_s:g} s "
                                  "(stopped): check the controller's power, the motor cable and the home "
                                  "sensor, then open the rig again")
            if waiting:
                clock.sleep(HOMING_POLL_S)
        return motors

    def set_zoom(self, zoom: float) -> None:
        self.move(self.zoom_motor, self.table.steps_for(zoom))

    def zoom(self) -> float:
        return self.table.zoom_at(self.position(self.zoom_motor))

    def um_per_px(self) -> float:
        return self.table.um_per_px(self.position(self.zoom_motor))
