"""Force sensors: the interface a sampler reads, whatever the device behind it.

A :class:`ForceSensor` sits on a gripper or a probe (``attached_to``) and gives one
:class:`ForceSample` per :meth:`~ForceSensor.read`: the force in µN, calibrated in software
(:class:`~fibrobot_core.calibration.force.ForceCalibration`), stamped on the rig's clock just
before the query went out and just after the reply came.  A reading at or beyond the sensor's
range is refused (:class:`ForceOverload`: a saturated sensor says nothing of the force); a
device that does not answer raises the :class:`~fibrobot_core.errors.DeviceError` subclass of
what went wrong (timeout, garbled reply, controller error), its message naming the sensor.

The drivers: :class:`.force_mcs.McsForceSensor` (``GF`` on an end-effector channel of a SmarAct
MCS) and :class:`.force_daq.DaqForceSensor` (an analog voltage on an NI DAQ); the rig profile's
``[[force_sensors]]`` chooses them (:mod:`.profile_force`, :func:`.force_open.open_force_sensors`).
"""

from __future__ import annotations

from dataclasses import dataclass

from fibrobot_core.calibration.force import NOMINAL, ForceCalibration
from fibrobot_core.errors import DeviceError

__all__ = ["ForceCalibration", "ForceOverload", "ForceSample", "ForceSensor"]


@dataclass(frozen=True)
class ForceSample:
    force_uN: float
    t_sent_s: float  # rig clock (bench.clock.now()) just before the query was sent
    t_received_s: float  # rig clock just after the reply came

    @property
    def t_s(self) -> float:
        return (self.t_sent_s + self.t_received_s) / 2


class ForceOverload(DeviceError):
    """|force| at or beyond the sensor's range: the reading is saturated."""


class ForceSensor:
    """One force sensor.  Subclasses give :meth:`_read_raw_uN` (the device's reading in µN,
    before the calibration) and :meth:`_tare`."""

    kind = "none"

    def __init__(self, name: str, attached_to: str, *, range_uN: float, max_rate_hz: float, clock,
                 calibration: ForceCalibration | None = None):
        self.name = name  # the profile's name, e.g. "W force"
        self.attached_to = attached_to  # the gripper or probe it sits on ("W", "S", ...)
        self.range_uN = float(range_uN)
        self.max_rate_hz = float(max_rate_hz)  # the highest sampling rate the device allows
        self.clock = clock  # the rig clock
        self.calibration = calibration or NOMINAL

    def read(self) -> ForceSample:
        """One calibrated reading; :class:`ForceOverload` when the sensor is saturated."""
        t_sent = self.clock.now()
        raw = self._read_raw_uN()
        t_received = self.clock.now()
        if abs(raw) >= self.range_uN:
            raise ForceOverload(f"{self.name}: the sensor reads {raw:+.1f} µN, at or beyond its range ±"
                                f"{self.range_uN:g} µN: the reading is saturated; take the load off {self.attached_to} "
                                "before measuring, or use a sensor with a larger range")
        return ForceSample(self.calibration.apply(raw), t_sent, t_received)

    def tare(self) -> None:
        """Zero the reading at the present load (the sensor unloaded)."""
        self._tare()

    def close(self) -> None:
        """Let go of the device."""

    def describe(self) -> str:
        cal = self.calibration
        how = (f"calibrated {cal.created} (scale {cal.scale:g}, offset {cal.offset_uN:g} µN)" if cal.calibrated
               else "not calibrated (the sensor's own reading)")
        return f"{self.name} on {self.attached_to}: {self.kind}, range ±{self.range_uN:g} µN, {how}"

    # the drivers' (McsForceSensor, DaqForceSensor): the interface's own say it plainly
    def _read_raw_uN(self) -> float:
        raise DeviceError(f"{self.name}: this force sensor has no driver that reads it")

    def _tare(self) -> None:
        raise DeviceError(f"{self.name}: this force sensor has no driver that tares it")
