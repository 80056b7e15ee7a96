"""A force sensor on an end-effector channel of a SmarAct MCS, read with ``GF<ch>`` and tared
with ``SZF<ch>`` (:meth:`~.mcs.McsController.force`, :meth:`~.mcs.McsController.zero_force`).

The controller's unit is converted here, in one place (:data:`GF_UNITS_PER_UN`): 1/10 µN as
ALBA-Synchrotron's public client documents ``GF``, not confirmed against SmarAct's MCS ASCII
manual (docs/hardware.md, "Force sensors").
"""

from __future__ import annotations

from fibrobot_core.errors import ControllerError, DeviceError
from fibrobot_core.hardware.force_sensors import ForceSensor
from fibrobot_core.hardware.profile_force import McsForceSpec

#: GF's value counts 1/10 µN: this many per µN (ALBA's client; unconfirmed against the MCS ASCII manual)
GF_UNITS_PER_UN = 10


class McsForceSensor(ForceSensor):
    kind = "mcs"

    def __init__(self, spec: McsForceSpec, controller, clock, calibration=None):
        super().__init__(spec.name, spec.attached_to, range_uN=spec.range_uN, max_rate_hz=spec.max_rate_hz,
                         clock=clock, calibration=calibration)
        self.spec = spec
        self.controller = controller
        self.channel = spec.channel

    def _read_raw_uN(self) -> float:
        try:
            return self.controller.force(self.channel) / GF_UNITS_PER_UN
        except DeviceError as exc:
            raise self._named(exc, "could not be read") from exc

    def _tare(self) -> None:
        try:
            self.controller.zero_force(self.channel)
        except DeviceError as exc:
            raise self._named(exc, "could not be tared") from exc

    def _named(self, exc: DeviceError, what: str) -> DeviceError:
        """The same kind of error, its message naming the sensor and where it is."""
        where = f"{self.name} (controller {self.spec.controller}, channel {self.channel}) {what}: {exc}"
        if isinstance(exc, ControllerError):
            named = ControllerError(exc.channel, exc.code, exc.name, exc.command)
            named.args = (f"{where}: is the sensor plugged into that end-effector channel?",)
            return named
        return type(exc)(where)

    def describe(self) -> str:
        return super().describe() + f" (MCS {self.spec.controller} channel {self.channel}, GF)"
