"""The rig's lights: the polarized backlight and the calibration light that
shows the jaws' markers, each an intensity in percent.

:class:`Light` is the interface (and, alone, a light without a driver: the
operator sets it by hand, the rig remembers what it was asked).  The drivers
the profile's ``[lights]`` choose (:func:`.light_open.open_lights`) are :class:`.light_serial.SerialAsciiLight`
(an LED controller's line protocol, its commands in the profile) and
:class:`.light_daq.NidaqLight` (an NI DAQ analog output).  A driven light is
set to 0 % when the rig opens (a known state; the device's own state at power-up
is not), and a light that can be read back is checked after every set.
"""

from __future__ import annotations

from fibrobot_core.errors import LimitError


class Light:
    """An illumination source with an intensity in percent.  ``intensity_percent`` is the last
    setting the device took (after its read-back, where it has one)."""

    driver = "none"  # what drives it: "none", "serial-ascii", "nidaqmx"
    readback = False  # whether the device can be asked its level

    def __init__(self, name: str):
        self.name = name
        self._percent = 0.0
        self.changed = None  # fn() after each set: the view changed (the rig's MotionRecord: frames after it)

    @property
    def intensity_percent(self) -> float:
        return self._percent

    @property
    def on(self) -> bool:
        return self._percent > 0

    @property
    def driven(self) -> bool:
        return self.driver != "none"

    def set_intensity_percent(self, percent: float) -> None:
        if not (isinstance(percent, (int, float)) and not isinstance(percent, bool) and 0.0 <= percent <= 100.0):
            raise LimitError(f"{self.name}: intensity must be 0 .. 100 %, got {percent!r}")
        self._do_set(float(percent))
        self._percent = float(percent)
        if self.changed is not None:
            self.changed()

    def _do_set(self, percent: float) -> None:
        """A light without a driver only remembers its setting; the drivers send it."""

    def read_percent(self) -> float | None:
        """The level the device reports now (percent), or None when it cannot be asked."""
        return None

    def describe(self) -> str:
        """One line for rig-check: the driver, where it is, the setting and its read-back."""
        return (f"{self.name}: no driver in the profile (its [lights] table): set it by hand "
                f"(the rig remembers {self._percent:g} %)")

    def close(self) -> None:
        """Let go of the device (the light stays as it was)."""
