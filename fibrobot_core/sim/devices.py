"""The simulated devices of a rig profile behind the real drivers.

Every controller whose url is "sim" gets a simulated MCS unit, and "sim"
optics a simulated Navitar controller, each registered on an in-process line
(``mcssim://NAME``, ``navsim://NAME``); the "sim" serial lights share one
simulated LED controller (``ledsim://NAME``) and the "sim" NI-DAQmx lights
one simulated DAQ (handed to the driver as its ``nidaqmx``); the hardware
layer's :class:`Rig`
opens those URLs with the real drivers as it would a serial port, and never
learns that a simulator is on the other end.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

from fibrobot_core.clock import VirtualClock
from fibrobot_core.hardware.profile import RigProfile
from fibrobot_core.hardware.profile_lights import NidaqLightSpec, SerialLightSpec
from fibrobot_core.hardware.rig import SIMULATED, Rig
from fibrobot_core.sim import protocol_ledsim, protocol_mcssim, protocol_navsim
from fibrobot_core.sim.daq import SimulatedDaq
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

    def __init__(self, rig: Rig, units: dict[str, McsSimulator], optics: NavitarSimulator | None,
                 lines: list[tuple[Callable[[str], None], Callable[[str], bool], str]]):
        self.rig = rig
        self.clock = rig.clock
        self.units = units
        self.optics = optics
        self._lines = lines  # (unregister, registered, name) of each in-process line

    @classmethod
    def open(cls, profile: RigProfile, *, clock=None, reference: bool = True) -> SimulatedDevices:
        """Register a simulator for each "sim" device and connect the rig (default: a virtual clock).
        The simulated controllers power up unreferenced, as real ones do; ``reference``: find the
        reference marks at once, through the driver (``Rig.reference``), as a bring-up would."""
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
        daq = SimulatedDaq() if any(
            isinstance(s, NidaqLightSpec) and s.simulated for s in profile.lights.values()) else None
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
            rig = Rig.open(profile, clock=clock, urls=urls, optics_url=optics_url, light_urls=light_urls, daq=daq)
        except BaseException:
            _take_down(lines)
            raise
        out = cls(rig, units, optics, lines)
        out.led_controller, out.daq = led, daq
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

    def open_lines(self) -> list[str]:
        """The names of this rig's in-process lines still registered."""
        return [name for _unregister, registered, name in self._lines if registered(name)]

    def close(self) -> None:
        self.rig.close()
        _take_down(self._lines)


def _axis_specs(profile: RigProfile) -> list:
    axes = profile.axes
    return list(axes.values()) if isinstance(axes, dict) else list(axes)


def _take_down(lines) -> None:
    for unregister, _registered, name in lines:
        unregister(name)
