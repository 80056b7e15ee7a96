"""The rig: controllers, axes and manipulators built from a profile.

``Rig.open(profile)`` connects every controller (the simulator's units for
``url = "sim"``, through the real driver and the in-process ``mcssim://``
line), and gives the axes by name, the three XYZ manipulators N, S, W with
their keep-out zones, and ``stop_all()``, which stops every axis on every
controller ahead of anything queued.  Events (psygnal, Qt-free) report
connection changes and positions; the GUI adapts them to Qt signals.
"""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass

from psygnal import Signal

from fibrobot_core.errors import DeviceError, Disconnected, LimitError
from fibrobot_core.hardware.axes import LinearAxis, MoveStatus, RotaryAxis, SoftLimits
from fibrobot_core.hardware.devices import Gripper, Light, XYStage, ZoomFocus
from fibrobot_core.hardware.mcs import McsController
from fibrobot_core.hardware.profile import KeepOut, OpticsSpec, RigProfile
from fibrobot_core.hardware.transport import LineTransport

_rig_ids = itertools.count()


class RigEvents:
    """Plain-Python signals of the rig (emitted from the thread that observed the change)."""

    connection_changed = Signal(str, bool)  # controller name, connected
    positions = Signal(dict)  # axis name -> position (µm / deg), a snapshot
    error = Signal(str)  # a one-line message for the operator


@dataclass
class Manipulator:
    """Three linear axes x, y, z of one manipulator (N, S or W), in its own frame."""

    name: str
    x: LinearAxis
    y: LinearAxis
    z: LinearAxis
    keep_out: tuple[KeepOut, ...] = ()

    def position_um(self) -> tuple[float, float, float]:
        return (self.x.position_um(), self.y.position_um(), self.z.position_um())

    def check(self, target_um: tuple[float, float, float]) -> None:
        """Refuse a target outside any axis's limits or inside a keep-out zone."""
        for axis, value in zip((self.x, self.y, self.z), target_um):
            axis.limits.check(axis.name, float(value), "µm")
        for box in self.keep_out:
            if box.contains(target_um):
                raise LimitError(
                    f"manipulator {self.name}: target {tuple(round(v, 1) for v in target_um)} µm is inside a "
                    f"keep-out zone {box.low} .. {box.high} µm"
                )

    def move_to_um(self, target_um: tuple[float, float, float]) -> list[MoveStatus]:
        """Move all three axes; checks the whole target before any axis moves."""
        target = tuple(float(v) for v in target_um)
        if len(target) != 3 or not all(math.isfinite(v) for v in target):
            raise LimitError(f"manipulator {self.name}: target must be three finite numbers (µm), got {target_um!r}")
        self.check(target)
        return [axis.move_to_um(v) for axis, v in zip((self.x, self.y, self.z), target)]


class Rig:
    def __init__(self, profile: RigProfile, controllers: dict[str, McsController], clock, simulators: dict,
                 optics: ZoomFocus | None = None):
        self.profile = profile
        self.optics = optics  # zoom and focus, or None when the profile has no motorized optics
        self.controllers = controllers
        self.clock = clock
        self.simulators = simulators  # controller name -> McsSimulator, for "sim" controllers
        self.optics_simulator = None  # the NavitarSimulator when the optics' url is "sim"
        self._registrations: list = []
        self.events = RigEvents()
        self.axes: dict[str, LinearAxis | RotaryAxis] = {}
        for spec in profile.axes:
            cls = RotaryAxis if spec.kind == "rotary" else LinearAxis
            self.axes[spec.name] = cls(spec.name, controllers[spec.controller], spec.channel,
                                       SoftLimits(*spec.limits), clock=clock, direction=spec.direction,
                                       speed=spec.speed)
        self.manipulators: dict[str, Manipulator] = {}
        for m in ("N", "S", "W"):
            if all(f"{m}.{a}" in self.axes for a in "xyz"):
                zones = tuple(k for k in profile.keep_out if k.manipulator == m)
                self.manipulators[m] = Manipulator(m, self.axes[f"{m}.x"], self.axes[f"{m}.y"],
                                                   self.axes[f"{m}.z"], zones)
        self.grippers = {m: Gripper(m, self.axes[f"gripper.{m}"]) for m in ("N", "S", "W")
                         if f"gripper.{m}" in self.axes}
        self.xy_stage = XYStage(self.axes["stage.x"], self.axes["stage.y"]) if {
            "stage.x", "stage.y"} <= set(self.axes) else None
        self.rotary = self.axes.get("rotary")
        self.backlight = Light("backlight")
        self.calibration_light = Light("calibration light")
        self._stop_lock = threading.Lock()

    @classmethod
    def open(cls, profile: RigProfile, *, clock=None) -> Rig:
        """Connect every controller of the profile (simulated ones on ``clock``,
        default: a virtual clock)."""
        from fibrobot_core.clock import VirtualClock
        from fibrobot_core.sim.mcs_simulator import default_unit
        from fibrobot_core.sim.protocol_mcssim import register, unregister

        clock = clock or VirtualClock()
        rig_id = next(_rig_ids)
        controllers, simulators = {}, {}
        registrations: list = []  # (unregister, name) of the in-process simulator lines
        optics = optics_sim = None
        try:
            for spec in profile.controllers:
                url = spec.url
                if url == "sim":
                    simulators[spec.name] = default_unit(spec.sim_unit, clock)
                    url = register(f"rig{rig_id}-{spec.name}", simulators[spec.name])
                    registrations.append((unregister, f"rig{rig_id}-{spec.name}"))
                ctl = McsController(LineTransport(url, baudrate=spec.baudrate, timeout_s=spec.timeout_s))
                ctl.connect()
                controllers[spec.name] = ctl
            if profile.optics is not None:
                optics, optics_sim = _open_optics(profile.optics, clock, f"rig{rig_id}-optics", registrations)
        except DeviceError:
            for ctl in controllers.values():
                ctl.transport.close()
            _unregister(registrations)
            raise
        rig = cls(profile, controllers, clock, simulators, optics)
        rig._registrations = registrations
        rig.optics_simulator = optics_sim
        try:
            for axis in rig.axes.values():
                axis.apply_speed()
        except DeviceError:
            rig.close()
            raise
        for name in controllers:
            rig.events.connection_changed.emit(name, True)
        return rig

    def stop_all(self) -> list[str]:
        """Stop every axis of every controller now; returns the problems (one
        line each) -- a controller that fails does not keep the others moving."""
        problems = []
        with self._stop_lock:
            threads, results = [], {}

            def stop(name: str, ctl: McsController) -> None:
                try:
                    results[name] = [str(e) for e in ctl.stop_all()]
                except DeviceError as exc:
                    results[name] = [f"{name}: {exc}"]

            for name, ctl in self.controllers.items():
                t = threading.Thread(target=stop, args=(name, ctl), name=f"stop-{name}")
                t.start()
                threads.append(t)
            for t in threads:
                t.join()
        for msgs in results.values():
            problems.extend(msgs)
        for msg in problems:
            self.events.error.emit(msg)
        return problems

    def positions(self) -> dict[str, float]:
        """Every axis's position (µm, deg), one pipelined poll per controller."""
        out = {}
        by_ctl: dict[str, list] = {}
        for spec in self.profile.axes:
            by_ctl.setdefault(spec.controller, []).append(spec)
        for name, specs in by_ctl.items():
            try:
                states = self.controllers[name].poll([s.channel for s in specs])
            except Disconnected:
                self.events.connection_changed.emit(name, False)
                raise
            for spec, state in zip(specs, states):
                axis = self.axes[spec.name]
                out[spec.name] = axis.direction * state.position / axis.scale
        self.events.positions.emit(out)
        return out

    def close(self) -> None:
        for ctl in self.controllers.values():
            ctl.transport.close()
        if self.optics is not None:
            self.optics.navitar.close()
        _unregister(self._registrations)


def _open_optics(spec: OpticsSpec, clock, sim_name: str, registrations: list) -> tuple[ZoomFocus, object]:
    """The Navitar controller of the profile (``url = "sim"``: a simulated one
    on ``clock``), checked by reading its product id."""
    from fibrobot_core.hardware.navitar import MagnificationTable, NavitarController

    url, simulator = spec.url, None
    if url == "sim":
        from fibrobot_core.sim.navitar_simulator import NavitarSimulator
        from fibrobot_core.sim.protocol_navsim import register, unregister

        simulator = NavitarSimulator(clock=clock)
        url = register(sim_name, simulator)
        registrations.append((unregister, sim_name))
    table = MagnificationTable(steps=spec.zoom_steps, zoom=spec.zoom_factors)
    navitar = NavitarController(url, zoom_motor=spec.zoom_motor, table=table)
    try:
        navitar.product_id()
    except DeviceError:
        navitar.close()
        raise
    return ZoomFocus(navitar), simulator


def _unregister(registrations: list) -> None:
    for unregister, name in registrations:
        unregister(name)
