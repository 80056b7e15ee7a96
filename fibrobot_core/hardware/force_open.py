"""The force sensors a rig profile's ``[[force_sensors]]`` names, opened with their drivers
(:mod:`.force_mcs`, :mod:`.force_daq`), each with its newest calibration from the rig's force
calibration store (:mod:`fibrobot_core.calibration.force`) applied."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from fibrobot_core.calibration.force import ForceCalibrationStore
from fibrobot_core.errors import BadInputError, DeviceError
from fibrobot_core.hardware.force_daq import DaqForceSensor
from fibrobot_core.hardware.force_mcs import McsForceSensor
from fibrobot_core.hardware.force_sensors import ForceSensor
from fibrobot_core.hardware.profile_force import McsForceSpec


def open_force_sensors(specs, controllers: Mapping[str, object], clock, *, daq=None,
                       calibrations: str | Path | ForceCalibrationStore | None = None) -> dict[str, ForceSensor]:
    """Sensor name -> sensor, in the profile's order.  ``controllers``: the rig's connected MCS units by
    name; ``daq``: the ``nidaqmx``-shaped module (default: the installed ``nidaqmx``; the simulator
    hands in its simulated DAQ); ``calibrations``: the force calibration store (a folder), or None (every
    sensor as it reads)."""
    store = calibrations if isinstance(calibrations, ForceCalibrationStore) or calibrations is None else \
        ForceCalibrationStore(calibrations)
    sensors: dict[str, ForceSensor] = {}
    try:
        for spec in specs:
            cal = latest_calibration(store, spec) if store is not None else None
            if isinstance(spec, McsForceSpec):
                sensors[spec.name] = McsForceSensor(spec, controllers[spec.controller], clock, calibration=cal)
            else:
                sensors[spec.name] = DaqForceSensor(spec, clock, daq, calibration=cal)
    except (DeviceError, BadInputError):
        for sensor in sensors.values():
            sensor.close()
        raise
    return sensors


def latest_calibration(store: ForceCalibrationStore, spec):
    """The newest calibration of ``spec``'s sensor in ``store`` (None: never calibrated); one made with
    the sensor on another gripper is refused."""
    found = store.latest(spec.name)
    if found is None:
        return None
    cal = found.calibration
    if cal.attached_to and cal.attached_to != spec.attached_to:
        raise BadInputError(f"force calibration {found.path} was made with {spec.name} on {cal.attached_to}; the "
                            f"profile puts it on {spec.attached_to}: calibrate it again where it is (or move the "
                            "file out of the folder to use the sensor uncalibrated)")
    return cal
