"""The rig: controllers, axes and manipulators built from a profile.

``Rig.open(profile)`` connects every controller through the real driver on
its URL (a serial port, ``socket://host:port``, or any line pyserial's
``serial_for_url`` opens: the simulator hands in its in-process
``mcssim://``/``navsim://`` lines through ``urls``), and gives the axes by
name, the three XYZ manipulators N, S, W with their keep-out zones, and
``stop_all()``, which stops every axis on every controller ahead of anything
queued.  Events (psygnal, Qt-free) report
connection changes and positions; the GUI adapts them to Qt signals.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass

from psygnal import Signal

from fibrobot_core.clock import RealClock
from fibrobot_core.errors import BadInputError, DeviceError, Disconnected, LimitError, ParameterError
from fibrobot_core.hardware.axes import LinearAxis, MoveStatus, RotaryAxis, SoftLimits
from fibrobot_core.hardware.devices import XYStage, ZoomFocus
from fibrobot_core.hardware.force_open import open_force_sensors
from fibrobot_core.hardware.force_sensors import ForceSensor
from fibrobot_core.hardware.grippers import rig_grippers, voltage_openings
from fibrobot_core.hardware.keep_alive import Heartbeat
from fibrobot_core.hardware.light_open import open_lights
from fibrobot_core.hardware.lights import Light
from fibrobot_core.hardware.mcs import McsController
from fibrobot_core.hardware.motion_record import MotionRecord
from fibrobot_core.hardware.navitar import MagnificationTable, NavitarController
from fibrobot_core.hardware.profile import KeepOut, OpticsSpec, RigProfile
from fibrobot_core.hardware.profile_checks import check_connected
from fibrobot_core.hardware.profile_force import check_force_connected
from fibrobot_core.hardware.referencing import AxisReference, reference_axes, unreferenced_axes
from fibrobot_core.hardware.transport import LineTransport

SIMULATED = "sim"  # a profile's url for the built-in simulator's device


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
    def __init__(self, profile: RigProfile, controllers: dict[str, McsController], clock,
                 optics: ZoomFocus | None = None, lights: Mapping[str, Light] | None = None,
                 force_sensors: Mapping[str, ForceSensor] | None = None):
        self.profile = profile
        self.optics = optics  # zoom and focus, or None when the profile has no motorized optics
        self.controllers = controllers
        self.clock = clock
        self.events = RigEvents()
        self.motion = MotionRecord(clock)  # when what the cameras see last changed (frames are exposed after)
        if optics is not None:
            optics.motion = self.motion
        self.axes: dict[str, LinearAxis | RotaryAxis] = {}
        for spec in profile.axes:
            cls = RotaryAxis if spec.kind == "rotary" else LinearAxis
            self.axes[spec.name] = cls(spec.name, controllers[spec.controller], spec.channel,
                                       SoftLimits(*spec.limits), clock=clock, direction=spec.direction,
                                       speed=spec.speed, motion=self.motion)
        self.manipulators: dict[str, Manipulator] = {}
        for m in profile.manipulators:
            zones = tuple(k for k in profile.keep_out if k.manipulator == m)
            self.manipulators[m] = Manipulator(m, self.axes[f"{m}.x"], self.axes[f"{m}.y"], self.axes[f"{m}.z"],
                                               zones)
        self.grippers = rig_grippers(profile, self.axes, controllers, clock)  # closed-loop or voltage
        self.xy_stage = XYStage(self.axes["stage.x"], self.axes["stage.y"]) if {
            "stage.x", "stage.y"} <= set(self.axes) else None
        self.rotary = self.axes.get("rotary")
        lights = dict(lights or {})  # the profile's [lights] keys -> their drivers; a light left out has none
        self.backlight = lights.get("backlight") or Light("backlight")
        self.calibration_light = lights.get("calibration") or Light("calibration light")
        for light in (self.backlight, self.calibration_light):
            light.changed = self.motion.ended  # a frame decided on is exposed after the light changed, too
        # the profile's [[force_sensors]] by name (each on a gripper or a probe: force_sensor_on)
        self.force_sensors: dict[str, ForceSensor] = dict(force_sensors or {})
        self.heartbeats: dict[str, Heartbeat] = {}  # controller name -> its keep-alive heartbeat (open())
        self._stop_lock = threading.Lock()
        self._safe = threading.local()  # this thread is bringing the rig to its safe state
        self._guard = None

    @classmethod
    def open(cls, profile: RigProfile, *, clock=None, urls: Mapping[str, str] | None = None,
             optics_url: str | None = None, light_urls: Mapping[str, str] | None = None, daq=None,
             force_calibrations=None) -> Rig:
        """Connect every controller of the profile, and its optics, on ``clock``
        (default: the real clock).  ``urls`` (controller name -> URL) and
        ``optics_url`` replace the profile's URLs: the simulator's lines for
        the devices whose url is "sim"; ``light_urls`` (``[lights]`` key -> URL) and ``daq`` (a
        ``nidaqmx``-shaped module) likewise for the lights (and the force sensors on a DAQ);
        ``force_calibrations``: the folder (or ``ForceCalibrationStore``) whose newest calibration of
        each force sensor is applied to it (None: the sensors as they read).  Each axis is checked against what its
        controller reports (its channel exists, its sensor is of the axis's
        kind) before anything is sent to it: :class:`ProfileError` names the
        axes that do not match."""
        clock = clock or RealClock()
        urls = dict(urls or {})
        controllers = {}
        optics = None
        lights = {}
        forces = {}
        try:
            for spec in profile.controllers:
                url = _url_of(f"controller {spec.name}", urls.get(spec.name, spec.url))
                ctl = McsController(LineTransport(url, baudrate=spec.baudrate, timeout_s=spec.timeout_s),
                                    keep_alive_ms=spec.keep_alive_ms)
                controllers[spec.name] = ctl
                ctl.connect()
            check_connected(profile, controllers)
            check_force_connected(profile, controllers)
            if profile.optics is not None:
                optics = _open_optics(profile.optics, optics_url or profile.optics.url, clock)
            lights = open_lights(profile.lights, urls=light_urls, daq=daq)
            forces = open_force_sensors(profile.force_sensors, controllers, clock, daq=daq,
                                        calibrations=force_calibrations)
        except (DeviceError, ParameterError, BadInputError):
            for light in lights.values():
                light.close()
            for ctl in controllers.values():
                ctl.transport.close()
            if optics is not None:
                optics.navitar.close()
            raise
        rig = cls(profile, controllers, clock, optics, lights, forces)
        try:
            for axis in rig.axes.values():
                axis.apply_speed()
        except DeviceError:
            rig.close()
            raise
        rig.heartbeats = {spec.name: Heartbeat(controllers[spec.name], clock, spec.keep_alive_ms)
                          for spec in profile.controllers}
        for name in controllers:
            rig.events.connection_changed.emit(name, True)
        return rig

    def force_sensor_on(self, attached_to: str) -> ForceSensor:
        """The force sensor on gripper (or probe) ``attached_to``."""
        for sensor in self.force_sensors.values():
            if sensor.attached_to == attached_to:
                return sensor
        on = ", ".join(f"{s.attached_to} ({s.name})" for s in self.force_sensors.values()) or "none"
        raise ParameterError(f"no force sensor on {attached_to!r} in rig profile {self.profile.source}; the force "
                             f"sensors are on: {on} ([[force_sensors]] attached_to)")

    def unreferenced(self) -> list[str]:
        """The axes whose position is unknown until referenced (asked now)."""
        return unreferenced_axes(self)

    def reference(self, axes: list[str] | None = None, *, check=None, on_group=None) -> list[AxisReference]:
        """Find the reference marks (:func:`.referencing.reference_axes`): ``axes`` or every axis, in
        the profile's order; ``check`` raises to stop (the axes searching are stopped)."""
        return reference_axes(self, axes, check=check, on_group=on_group)

    def set_motion_guard(self, check) -> None:
        """``check()`` is asked before every motion command of every controller and raises to refuse
        it (the stop latch: nothing moves after STOP ALL), except inside :meth:`safe_motion`."""
        self._guard = check
        for ctl in self.controllers.values():
            ctl.guard = None if check is None else self._check_motion

    def _check_motion(self) -> None:
        guard = self._guard
        if guard is not None and not getattr(self._safe, "on", False):
            guard()

    @contextlib.contextmanager
    def safe_motion(self):
        """The motions of the safe state (tips raised, jaws opened) on this thread: allowed after a stop."""
        was = getattr(self._safe, "on", False)
        self._safe.on = True
        try:
            yield
        finally:
            self._safe.on = was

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

    def reconnect(self, name: str) -> list[int]:
        """Reconnect controller ``name`` (its line lost, or power cycled) as :meth:`open` connects
        it: its axes checked against what it reports now (:class:`ProfileError` if another unit
        answers) and their speeds sent again (a power-cycled MCS has forgotten them: SCLS 0 would
        be full speed).  Returns the channels that lost their reference."""
        ctl = self.controllers[name]
        lost = ctl.reconnect()
        check_connected(self.profile, {name: ctl})
        for spec in self.profile.axes:
            if spec.controller == name:
                self.axes[spec.name].apply_speed()
        self.events.connection_changed.emit(name, True)
        return lost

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
        out.update(voltage_openings(self.grippers))  # (end effectors: read back, not polled as positioners)
        self.events.positions.emit(out)
        return out

    def close(self) -> None:
        for beat in self.heartbeats.values():
            beat.stop()
        for ctl in self.controllers.values():
            try:
                ctl.release_keep_alive()  # closed on purpose: not a dead host
            except DeviceError:
                pass
            ctl.transport.close()
        if self.optics is not None:
            self.optics.navitar.close()
        for light in (self.backlight, self.calibration_light):
            light.close()
        for sensor in self.force_sensors.values():
            sensor.close()


def _url_of(what: str, url: str) -> str:
    if url == SIMULATED:
        raise ParameterError(f"{what}: url = \"sim\" is the built-in simulator's device: open the simulated rig "
                             "(fibrobot --sim, or open_bench) rather than the devices alone")
    return url


def _open_optics(spec: OpticsSpec, url: str, clock) -> ZoomFocus:
    """The Navitar controller of the profile on ``url``, checked by reading its product id, its motors
    homed if they need it (``[optics] home``)."""
    table = MagnificationTable(steps=spec.zoom_steps, zoom=spec.zoom_factors)
    navitar = NavitarController(_url_of("optics", url), zoom_motor=spec.zoom_motor, table=table)
    try:
        navitar.product_id()
        homed = navitar.home_at_start(spec.home, clock=clock, timeout_s=spec.home_timeout_s)
    except DeviceError:
        navitar.close()
        raise
    optics = ZoomFocus(navitar)
    optics.homed_motors = tuple(homed)
    return optics
