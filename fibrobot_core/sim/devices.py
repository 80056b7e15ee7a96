"""The simulated devices of a rig profile behind the real drivers.

Every controller whose url is "sim" gets a simulated MCS unit, and "sim"
optics a simulated Navitar controller, each registered on an in-process line
(``mcssim://NAME``, ``navsim://NAME``); the "sim" serial lights share one
simulated LED controller (``ledsim://NAME``) and the "sim" NI-DAQmx lights
and force sensors one simulated DAQ (handed to the driver as its ``nidaqmx``).
A force sensor on a simulated controller's end-effector channel, or on the
simulated DAQ, gets the profile's ``[force_sensors.simulated]`` physics and
its range; its load is 0 until :meth:`SimulatedDevices.set_force_load`; the hardware
layer's :class:`Rig`
opens those URLs with the real drivers as it would a serial port, and never
learns that a simulator is on the other end.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

from fibrobot_core.clock import VirtualClock
from fibrobot_core.hardware.profile import RigProfile
from fibrobot_core.hardware.profile_force import DaqForceSpec, McsForceSpec
from fibrobot_core.hardware.profile_lights import NidaqLightSpec, SerialLightSpec
from fibrobot_core.hardware.rig import SIMULATED, Rig
from fibrobot_core.sim import protocol_ledsim, protocol_mcssim, protocol_navsim
from fibrobot_core.sim.daq import SimForceTransducer, SimulatedDaq
from fibrobot_core.sim.force_sensor import SimForceSensor
from fibrobot_core.sim.led_controller import LedControllerSimulator
from fibrobot_core.sim.limit_watch import LimitWatch
from fibrobot_core.sim.mcs_simulator import McsSimulator, default_unit
from fibrobot_core.sim.navitar_simulator import NavitarSimulator

_rig_ids = itertools.count()


class SimulatedDevices:
    """The rig of ``profile`` with its "sim" devices simulated on ``clock``.

    ``units``: controller name -> :class:`McsSimulator` (the simulator's side
    of each line: its received commands, faults, true positions);
    ``optics``: the :class:`NavitarSimulator`, or None; ``led_controller``
    and ``daq``: the simulated lights' devices, or None.  :meth:`close` closes
    the rig and takes the lines down.
    """

    led_controller: LedControllerSimulator | None = None
    daq: SimulatedDaq | None = None
    force_devices: dict  # force sensor name -> its simulated device (SimForceSensor, SimForceTransducer)

    def __init__(self, rig: Rig, units: dict[str, McsSimulator], optics: NavitarSimulator | None,
                 lines: list[tuple[Callable[[str], None], Callable[[str], bool], str]]):
        self.rig = rig
        self.clock = rig.clock
        self.units = units
        self.optics = optics
        self._lines = lines  # (unregister, registered, name) of each in-process line

    @classmethod
    def open(cls, profile: RigProfile, *, clock=None, reference: bool = True,
             force_calibrations=None) -> SimulatedDevices:
        """Register a simulator for each "sim" device and connect the rig (default: a virtual clock).
        The simulated controllers power up unreferenced, as real ones do; ``reference``: find the
        reference marks at once, through the driver (``Rig.reference``), as a bring-up would.
        ``force_calibrations``: the force calibration store applied to the force sensors (Rig.open)."""
        clock = clock or VirtualClock()
        prefix = f"rig{next(_rig_ids)}"
        units: dict[str, McsSimulator] = {}
        urls: dict[str, str] = {}
        lines: list = []
        optics = optics_url = None
        for spec in profile.controllers:
            if spec.url == SIMULATED:
                name = f"{prefix}-{spec.name}"
                units[spec.name] = default_unit(spec.sim_unit, clock)
                urls[spec.name] = protocol_mcssim.register(name, units[spec.name])
                lines.append((protocol_mcssim.unregister, protocol_mcssim.registered, name))
        if profile.optics is not None and profile.optics.url == SIMULATED:
            name = f"{prefix}-optics"
            optics = NavitarSimulator(clock=clock)
            optics_url = protocol_navsim.register(name, optics)
            lines.append((protocol_navsim.unregister, protocol_navsim.registered, name))
        led = LedControllerSimulator(clock) if any(
            isinstance(s, SerialLightSpec) and s.simulated for s in profile.lights.values()) else None
        daq = SimulatedDaq(clock=clock) if any(
            isinstance(s, NidaqLightSpec) and s.simulated for s in profile.lights.values()) or any(
            isinstance(s, DaqForceSpec) and s.is_simulated for s in profile.force_sensors) else None
        forces = _simulated_force_sensors(profile, units, daq, clock)
        light_urls = {}
        if led is not None:
            name = f"{prefix}-lights"
            url = protocol_ledsim.register(name, led)
            lines.append((protocol_ledsim.unregister, protocol_ledsim.registered, name))
            light_urls = {k: url for k, s in profile.lights.items() if isinstance(s, SerialLightSpec) and s.simulated}
        watch = LimitWatch()
        for name, unit in units.items():
            watch.watch(name, unit, [a for a in _axis_specs(profile) if a.controller == name])
        try:
            rig = Rig.open(profile, clock=clock, urls=urls, optics_url=optics_url, light_urls=light_urls, daq=daq,
                           force_calibrations=force_calibrations)
        except BaseException:
            _take_down(lines)
            raise
        out = cls(rig, units, optics, lines)
        out.led_controller, out.daq = led, daq
        out.force_devices = forces
        out.limit_watch = watch  # every absolute move on the wire against the profile's soft limits
        if reference:
            try:
                rig.reference()
            except BaseException:
                out.close()
                raise
        return out

    def light_level(self, key: str) -> float | None:
        """The share of full light that light ``key`` ("backlight", "calibration") gives, from its
        simulated device's own state (what it was told on the wire); None when no simulated device
        drives it (a light without a driver: the operator's hand sets it as asked)."""
        spec = self.rig.profile.lights.get(key)
        if isinstance(spec, SerialLightSpec) and self.led_controller is not None:
            return self.led_controller.output_fraction(spec.channel)
        if isinstance(spec, NidaqLightSpec) and self.daq is not None:
            return self.daq.output_fraction(spec.physical_channel)
        return None

    def force_device(self, name: str) -> SimForceSensor | SimForceTransducer:
        """The simulated device of force sensor ``name`` (its physics, its load callback)."""
        try:
            return self.force_devices[name]
        except KeyError:
            raise KeyError(f"no simulated force sensor {name!r}; the simulated ones: "
                           f"{', '.join(self.force_devices) or 'none'}") from None

    def set_force_load(self, name: str, load_uN) -> None:
        """What loads force sensor ``name`` from now on: a function of nothing giving µN (or a number)."""
        self.force_device(name).load_uN = load_uN if callable(load_uN) else (lambda v=float(load_uN): v)

    def open_lines(self) -> list[str]:
        """The names of this rig's in-process lines still registered."""
        return [name for _unregister, registered, name in self._lines if registered(name)]

    def close(self) -> None:
        self.rig.close()
        _take_down(self._lines)


def _simulated_force_sensors(profile: RigProfile, units: dict[str, McsSimulator], daq: SimulatedDaq | None,
                             clock) -> dict:
    """Each simulated force sensor's device, given the profile's ``[force_sensors.simulated]`` physics and
    range: the simulated controller's force channel, or a transducer on the simulated DAQ's input.  A
    channel the simulator has no force sensor on is left as it is (the rig's opening refuses it)."""
    out: dict = {}
    for i, spec in enumerate(profile.force_sensors):
        sim = spec.simulated
        if isinstance(spec, McsForceSpec) and spec.controller in units:
            channels = units[spec.controller].channels
            device = channels[spec.channel].force if spec.channel < len(channels) else None
            if device is not None:
                device.noise_uN, device.drift_uN_per_s = sim.noise_uN, sim.drift_uN_per_s
                device.offset_uN, device.range_uN = sim.offset_uN, spec.range_uN
                out[spec.name] = device
        elif isinstance(spec, DaqForceSpec) and spec.is_simulated and daq is not None \
                and spec.physical_channel in daq.inputs:
            k = spec.sensitivity_uN_per_V
            out[spec.name] = daq.attach(spec.physical_channel, SimForceTransducer(
                sensitivity_uN_per_V=k, offset_V=spec.offset_V + sim.offset_uN / k, noise_V=abs(sim.noise_uN / k),
                drift_V_per_s=sim.drift_uN_per_s / k, t0_s=clock.now(), seed=i))
    return out


def _axis_specs(profile: RigProfile) -> list:
    axes = profile.axes
    return list(axes.values()) if isinstance(axes, dict) else list(axes)


def _take_down(lines) -> None:
    for unregister, _registered, name in lines:
        unregister(name)
