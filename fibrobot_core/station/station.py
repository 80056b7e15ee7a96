"""The station: an open rig with its calibrations, imaging settings and run folder (no Qt).

One object that the GUI (through a thin thread adapter), the CLI and
scripts share.  It has no thread of its own: its methods run on the
caller's thread (the GUI's worker thread, the CLI's main thread) and block
until done; :meth:`Station.stop_all`, :meth:`pause`, :meth:`abort` and
:meth:`submit` are the exceptions, safe from any thread while another
method runs.

The stop contract (docs/architecture.md): :meth:`stop_all` stops every axis
at once and aborts whatever procedure runs (a cycle with its recovery and
ready approach, a calibration run, a reconnect, the opening); the stop is
latched: every procedure refuses to move until :meth:`resume`, and nothing a
stopped procedure does clears it (a stopped move is not a finished one).

The wet mode runs on Fibrobot I (one top camera), the others on Fibrobot
II.  Calibrations come from ``calibration`` (a store folder or a file) if
given, else from the rig's store in the data folder; on the simulated rig a
missing one is made and kept in that store (said), on a real rig it is
named so that the operator makes it.
"""

from __future__ import annotations

import time
from pathlib import Path

from fibrobot_core.automation.control import SequenceControl
from fibrobot_core.automation.imaging_profile import ImagingProfileStore
from fibrobot_core.automation.motion import MotionParams, Phase, retract_to_safe_state, run_phase
from fibrobot_core.automation.override import QueueSupervisor
from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.automation.run_params import RunParams, as_run_params, params_hash, with_motion
from fibrobot_core.automation.sequence import CycleResult, GraspCycle, ready_positions
from fibrobot_core.automation.targets import detect
from fibrobot_core.calibration.run import CalibrationSettings
from fibrobot_core.calibration.store import (
    CalibrationStore,
)
from fibrobot_core.errors import BadInputError, Disconnected, FibrobotError
from fibrobot_core.hardware.profile import builtin_profile, load_profile
from fibrobot_core.hardware.referencing import reference_plan
from fibrobot_core.sim.fault_spec import faults_for_unit, parse_faults
from fibrobot_core.sim.sample_mix import make_scene
from fibrobot_core.station import heights, sensor_check
from fibrobot_core.station.bench import open_bench
from fibrobot_core.station.calibrations_in_use import NEEDED, CalibrationsInUse
from fibrobot_core.station.data_dir import DataDir
from fibrobot_core.station.events import StationEvents, StationState
from fibrobot_core.station.imaging import StationImaging
from fibrobot_core.station.skip_list import SkipList
from fibrobot_core.station.stop import StopLatch, Stopped
from fibrobot_core.zoom import DEFAULT_ZOOM, same_zoom

RIG_SEED = 0  # the simulated rig's cameras (their small misalignments): fixed, so calibrations carry over
_OWN = object()  # "the station's own" (supervisor), where None means none


__all__ = ["NEEDED", "CycleRefused", "Station", "Stopped"]


class CycleRefused(BadInputError):
    """A cycle that cannot start (said before anything moves)."""


class Station(CalibrationsInUse):
    """The open rig: bench, calibrations in use, imaging, run folder, and what runs on them."""

    def __init__(self, mode: str, *, profile=None, zoom: float = DEFAULT_ZOOM, calibration=None,
                 data: DataDir | None = None, run: RunFolder | None = None, keep_runs: bool = False,
                 progress=None, params: MotionParams | None = None, supervisor=None,
                 control: SequenceControl | None = None, events: StationEvents | None = None,
                 realtime: bool = False, calibration_settings: CalibrationSettings | None = None,
                 allow_uncalibrated: bool = False, seed: int = 0, latch: StopLatch | None = None,
                 bring_up: bool = False, run_params: RunParams | None = None, also_needs: tuple[str, ...] = ()):
        """``profile``: a RigProfile, a path, or None for the mode's built-in simulated rig.
        ``also_needs``: manipulators calibrated beyond the mode's (a bending test's probe, W, in the
        dry-fiber mode).
        ``calibration``: a store folder or one calibration file to use (refused, never replaced,
        when it lacks what the mode needs); None: the rig's store in ``data``.  ``run``: the run
        folder the cycles go to; ``keep_runs``: the station makes its own in ``data.runs`` (and a new
        one on :meth:`new_run`).  ``allow_uncalibrated`` (the application): a real rig opens
        without the mode's calibrations (``frames`` None, ``missing`` names them) so that they can
        be made; cycles are refused until they are there.  ``latch``: the stop (a front end makes it
        before the opening, so that STOP ALL during the opening stops it too).  ``bring_up``: the
        simulated rig is left as it powered up -- unreferenced, nothing calibrated on first use -- so
        that it is brought up with the operator's own actions, as a real rig is (reference,
        calibrate, autofocus, touch-down).  ``run_params``: the parameter tree the cycles run with
        (:class:`RunParams`: rules and motion; default: the defaults); ``params``, if given, its motion."""
        if mode not in NEEDED:
            raise BadInputError(f"mode must be one of {', '.join(NEEDED)}; got {mode!r}")
        self.mode, self.seed = mode, seed
        self._run_params = as_run_params(run_params) if params is None else with_motion(run_params, params)
        self.zoom = float(zoom)  # the zoom the calibrations in use hold for
        self._progress = progress or (lambda message: None)
        self.control = control or (latch.control if latch is not None else SequenceControl())
        if latch is not None and latch.control is not self.control:
            raise ValueError("the stop latch must abort the station's own control")
        self.latch = latch or StopLatch(self.control)
        self.events = events or StationEvents()
        self.skips = SkipList(on_change=self.events.skips.emit)  # failed targets of the sample on the stage
        self.supervisor = supervisor
        self.queue_supervisor = QueueSupervisor(self.control)  # answered by another thread (the GUI)
        self.calibration_settings = calibration_settings
        self.allow_uncalibrated = allow_uncalibrated or bring_up
        self.also_needs = tuple(also_needs)
        self.bring_up = bring_up
        self.data = data or DataDir.default()
        self._needs_recovery = False  # the last procedure ended in a fault or a stop: recover before a cycle
        self._at_ready = False  # the grippers waiting at their ready positions
        self.profile = profile if profile is not None and not isinstance(profile, (str, Path)) else \
            load_profile(profile or builtin_profile(mode))
        if mode == "wet" and self.profile.layout != "top":
            raise BadInputError("the wet mode runs on Fibrobot I's top camera: use a rig profile with layout = \"top\"")
        if mode != "wet" and self.profile.layout != "stereo":
            raise BadInputError(f"the {mode} mode needs Fibrobot II's two tilted cameras (layout = \"stereo\")")
        self.store = CalibrationStore(self.data.calibrations(self.profile.name))
        self.rig_compliance = sensor_check.latest_compliance(self)  # the last sensor check's (None: never)
        self.source = None if calibration is None else Path(calibration)
        self.say(f"opening {self.profile.name} ({mode})")
        self.bench = open_bench(self.profile, zoom=zoom, seed=RIG_SEED, scene=make_scene(mode, seed),
                                realtime=realtime, reference=False,
                                force_calibrations=self.data.force_calibrations(self.profile.name))
        self.rig = self.bench.rig
        self.latch.attach(self.rig)  # (a stop that came during the opening stops the rig now)
        self.unreferenced: tuple[str, ...] = ()
        self._checks = {"rig": self.bench.identity(), "warn": self.say}  # what a calibration is checked against
        self.imaging = StationImaging(self.bench, ImagingProfileStore(self.data.imaging(self.profile.name)),
                                      self.events, self.say, on_vision=self._vision_from_profile)
        self.keep_runs = keep_runs
        self.run = run
        try:
            self._check_not_stopped()
            self._reference_at_opening()
            self.calibrations = self._calibrations(zoom)
            self._use(self.calibrations)
            self._prepare()
            if self.run is None and keep_runs:
                self.run = RunFolder(self.data.runs, mode)
            if self.run is not None:
                self.run.write_setup(profile=self.profile, calibrations=self.calibrations, params=self.params,
                                     vision_params=self.vision_params, mode=mode)
                self.say(f"run folder {self.run.folder}")
            self.imaging.apply_zoom_profile()
        except BaseException:
            self.latch.detach()
            self.bench.close()
            raise
        if not self.bench.simulated:
            self.say(f"real rig {self.profile.name}: nothing moves until you jog or auto-grasp"
                     + (f"; {', '.join(self.missing)} not calibrated at zoom {self.zoom:g} (Rig > Calibrate)"
                        if self.missing else ""))

    # -- referencing ----------------------------------------------------------------
    def _reference_at_opening(self) -> None:
        """The simulated rig powers up unreferenced, as a real one does, and is referenced here by the
        operator's own procedure (:meth:`reference`: said in the log, stoppable); a real rig moves
        nothing at opening: what is unreferenced is said, with what to do."""
        self.unreferenced = tuple(self.rig.unreferenced())
        if not self.unreferenced:
            return
        if self.bench.simulated and not self.bring_up:
            self.say("the simulated rig powered up unreferenced, as a real one does: referencing every axis "
                     "(the procedure of Rig > Reference; STOP ALL stops it)")
            self.reference()
        else:
            self.say(f"{len(self.unreferenced)} axes are not referenced ({', '.join(self.unreferenced)}): their "
                     "positions are unknown and nothing moves absolutely until Rig > Reference (or fibrobot "
                     "reference) has found their reference marks")

    def reference(self, axes: list[str] | None = None) -> list:
        """Find the reference marks of ``axes`` (None: every axis) in the profile's order (Z axes first,
        upward): the axes move while their positions are unknown, so the keep-out zones cannot be
        checked until it is done.  Progress as events; STOP ALL or Abort stops the searching axes."""
        self._begin()
        plan = reference_plan(self.rig, axes)
        self.say("referencing " + "; then ".join(", ".join(g) for g in plan) + ": the axes move to find their "
                 "reference marks, and the keep-out zones cannot be checked until their positions are known")

        def on_group(names, k, n) -> None:
            self.say(f"referencing {', '.join(names)} ({k + 1} of {n})")
            self.events.progress.emit(f"referencing {', '.join(names)}", k / n)

        self._at_ready = False
        try:
            done = self.rig.reference(axes, check=self.control.checkpoint, on_group=on_group)
        except BaseException as exc:
            self.unreferenced = tuple(self.rig.unreferenced()) if not isinstance(exc, KeyboardInterrupt) else \
                self.unreferenced
            self.events.error.emit(f"referencing: {exc}")
            raise
        self.unreferenced = tuple(self.rig.unreferenced())
        self.events.progress.emit("referenced", 1.0)
        self.say(f"referenced {len(done)} axes: their positions are absolute now"
                 + (f"; still unreferenced: {', '.join(self.unreferenced)}" if self.unreferenced else ""))
        self.events.referenced.emit(done)
        self.report_devices()
        return done

    # -- the parameters ----------------------------------------------------------------
    @property
    def vision_params(self) -> RunParams:
        """The one parameter tree every cycle, detection and live analysis runs with (rules and motion);
        each cycle is handed this very object (``GraspCycle.vision_params``, its motion as ``params``)."""
        return self._run_params

    @vision_params.setter
    def vision_params(self, params) -> None:
        """A RunParams replaces the tree; a VisionParams its analysis part (the motion kept); None: the defaults."""
        if params is not None and not isinstance(params, RunParams):
            params = with_motion(params, self._run_params.motion)
        self._run_params = as_run_params(params)

    @property
    def params(self) -> MotionParams:
        """The motion of :attr:`vision_params`."""
        return self._run_params.motion

    @params.setter
    def params(self, motion: MotionParams) -> None:
        self._run_params = with_motion(self._run_params, motion)

    def _vision_from_profile(self, params) -> RunParams:
        """An imaging profile's per-zoom tables in place of the tree's own (the rules stay)."""
        self._run_params = self._run_params.with_imaging(params)
        return self._run_params

    def pace(self) -> None:
        """The simulated rig's clock follows the wall clock from here on (motion takes as long as on a
        rig, as an operator watches it); a real rig's clock is the wall clock already."""
        if self.bench.virtual_time:
            self.bench.clock.pace()

    # -- imaging ---------------------------------------------------------------------
    def set_imaging(self, changes: dict) -> None:
        """zoom, focus_steps, exposure_us, gain_db, backlight_percent; a zoom brings its imaging profile.
        The settings read back go out as an ``imaging`` event (also when a setting was refused)."""
        try:
            moving = sorted(set(changes) & {"zoom", "focus_steps"})
            if moving and self.latch.is_set():  # (the optics' motors move too: not while stopped)
                raise Stopped(f"{' and '.join(moving)} not changed: stopped ({self.latch.reason}); resume first")
            self.imaging.set(changes)
            optics = self.rig.optics
            if "zoom" in changes and optics is not None and not same_zoom(optics.zoom(), self.zoom):
                self.events.error.emit(f"zoom {optics.zoom():.2f}: the calibrations are for zoom {self.zoom:g}; "
                                       "cycles are refused until the zoom is back or the rig is calibrated at "
                                       "this zoom")
        finally:
            self.imaging.report(self.zoom)

    def inject_faults(self, spec: str) -> dict:
        """The fault soak (docs/automation.md): the simulated controllers answer with the faults of
        ``spec`` (``drop=0.05,garble=0.05,error=0.02,disconnect_every=500``, rates per reply) from now
        on; refused on a real rig.  Returns the faults set."""
        if not self.bench.simulated:
            raise BadInputError("--faults injects faults into the simulated controllers: not on a real rig")
        fields = parse_faults(spec)
        for k, unit in enumerate(self.bench.simulation.devices.units.values()):
            unit.set_faults(faults_for_unit(fields, k))
        return fields

    def incidents(self) -> dict:
        """What the controllers' drivers met and handled (retried replies, reopened lines), by kind;
        on the simulated rig also the absolute moves seen on the wire and those outside the soft limits."""
        counts: dict = {}
        for ctl in self.rig.controllers.values():
            for kind, n in ctl.counts.items():
                counts[kind] = counts.get(kind, 0) + n
        watch = getattr(getattr(self.bench.simulation, "devices", None), "limit_watch", None)
        if watch is not None:
            counts["absolute moves sent"] = watch.moves
            counts["moves outside the soft limits"] = watch.outside_count
        return counts

    # -- reporting -------------------------------------------------------------
    def say(self, message: str) -> None:
        self.events.status.emit(message)
        self._progress(message)

    @property
    def significant_bits(self) -> tuple[int, ...]:
        """Each camera's significant bits (its pixel format), what the analysis of its frames uses."""
        return tuple(c.significant_bits for c in self.bench.cameras)

    @property
    def simulated(self) -> bool:
        return self.bench.simulated

    def state(self) -> StationState:
        return StationState(
            mode=self.mode, profile_name=self.profile.name, simulated=self.bench.simulated,
            manipulators=tuple(self.rig.manipulators), cameras=tuple(c.name for c in self.bench.cameras),
            image_shape=tuple(self.image_shape), frames=self.frames, missing=tuple(self.missing), zoom=self.zoom,
            calibration_store=str(self.store.folder), run_folder=None if self.run is None else str(self.run.folder),
            significant_bits=self.significant_bits, unreferenced=self.unreferenced,
            controllers=tuple((c.name, tuple(a.name for a in self.profile.axes if a.controller == c.name))
                              for c in self.profile.controllers))

    # -- preparing ----------------------------------------------------------------
    def _prepare(self) -> None:
        """Lights for imaging, the sample in focus and the grippers at their ready positions on the
        simulated rig; a real rig moves nothing here (its grippers go to ready before the first cycle)."""
        rig = self.rig
        rig.calibration_light.set_intensity_percent(0.0)
        rig.backlight.set_intensity_percent(100.0)
        self.image_shape = self.bench.cameras[0].grab().image.shape
        if self.frames is None:
            self.checker = None
            return
        self.checker = GraspCycle(self.bench, self.frames, self.mode, params=self.params).checker
        if self.bench.simulated and not self.bring_up:  # (brought up, it is prepared as a real rig is)
            self.bench.simulation.focus_sample()
            try:
                self._to_ready()
            except FibrobotError as exc:
                self._ended_badly("the grippers' ready approach", exc)
                raise
            if self.frames.guessed:  # (measured on first use, as its calibrations are)
                heights.touch_down_all(self, begin=False)

    def _to_ready(self) -> None:
        """Every calibrated gripper up and to its ready position outside the view (also those this mode
        does not use), the mode's grippers open; under the control, so that a stop is seen."""
        self._check_not_stopped()
        rig, control = self.rig, self.control
        ready = ready_positions(rig, self.frames, self.checker, self.image_shape, self.params)
        current = self.checker.current_positions()
        up = {g: self.checker.glass_safe_position(g, current[g]) for g in ready}
        run_phase(rig, self.checker, Phase("up", up, self.params.approach_speed_um_s), control=control)
        run_phase(rig, self.checker, Phase("to ready", ready, self.params.approach_speed_um_s), control=control)
        for g in NEEDED[self.mode]:
            rig.grippers[g].open_to_um(self.params.opening_um).wait(check=control.checkpoint)
        self._park_uncalibrated()
        self._at_ready = True

    def _park_uncalibrated(self) -> None:
        """A manipulator without a calibration cannot be checked against the others:
        it goes up and back to the calibration's parking position, out of the way."""
        park = CalibrationSettings().park_um
        for name, m in self.rig.manipulators.items():
            if name in self.frames:
                continue
            self.say(f"{name} is not calibrated: parked at {park} µm (its own frame), out of the way")
            x, y, z = m.position_um()
            m.z.move_to_um(max(z, park[2])).wait(check=self.control.checkpoint)
            for st in m.move_to_um((park[0], park[1], max(z, park[2]))):
                st.wait(check=self.control.checkpoint)

    def new_sample(self, seed: int | None = None) -> None:
        """A fresh generated sample on the stage, the stage turned back to 0 (the simulated rig); the
        skip list cleared (its targets were the last sample's)."""
        if not self.bench.simulated:
            raise BadInputError("a real rig's sample is the one on the holder: place the next one, clear the "
                                "skip list (the application's Skipped tab: Clear), then auto-grasp")
        self.clear_skips("a new sample")
        self.seed = self.seed + 1 if seed is None else seed
        self.bench.simulation.load_scene(make_scene(self.mode, self.seed), seed=self.seed)
        rotary = self.rig.rotary
        try:
            if rotary is not None and abs(rotary.angle_deg()) > 1e-3:
                self._begin()
                rotary.move_to_deg(0.0).wait(check=self.control.checkpoint)
        except FibrobotError as exc:
            self._ended_badly("the stage's turn back to 0°", exc)
            raise

    def clear_skips(self, why: str = "cleared by the operator") -> int:
        """Every target may be chosen again (the operator's Clear; a new sample); how many were skipped."""
        n = self.skips.clear()
        if n:
            self.say(f"skip list {why}: {n} target{'s' if n != 1 else ''} may be chosen again")
        return n

    def sample_changed(self) -> None:
        """The operator placed another sample (a real rig; the simulated rig's :meth:`new_sample` also
        generates it): the skip list is cleared."""
        if self.bench.simulated:
            self.new_sample()
        else:
            self.clear_skips("cleared: another sample on the holder")

    def stage_angle_deg(self) -> float:
        """The rotary stage's angle now (0 on a rig without one)."""
        rotary = self.rig.rotary
        return 0.0 if rotary is None else float(rotary.angle_deg())

    def grippers_in_use(self) -> tuple[str, ...]:
        """The grippers the mode's cycles close."""
        return tuple(NEEDED[self.mode])

    def _ended_badly(self, what: str, exc: BaseException) -> list[str]:
        """A procedure outside a cycle's own handler was stopped or faulted: the safe state (every axis
        stopped, the tips raised), each motion said; the next cycle recovers first."""
        self._needs_recovery = True
        self._at_ready = False
        self.events.error.emit(f"{what}: {exc}")
        problems = retract_to_safe_state(self.rig, self.checker, log=self.say)
        if problems:
            self.events.error.emit(f"safe state not reached: {'; '.join(problems)}")
        return problems

    # -- the stop -------------------------------------------------------------------
    def stop_all(self, reason: str = "STOP ALL pressed") -> list[str]:
        """From any thread, at once: every axis stopped (ahead of anything queued), the running
        procedure aborted, and the stop latched until :meth:`resume`.  Returns the problems met."""
        problems = self.latch.trip(reason)
        self.events.stopped.emit(reason, problems)
        return problems

    @property
    def stopped(self) -> bool:
        return self.latch.is_set()

    def resume(self) -> None:
        """The operator's word that the rig may move again after a stop."""
        if self.latch.clear():
            self.events.resumed.emit()

    def _check_not_stopped(self) -> None:
        self.latch.check()

    def _begin(self) -> None:
        """A new procedure at the operator's request: refused while stopped; a previous Abort is
        spent (the stop is not: it is checked again after the reset, so one that came between counts)."""
        self.latch.begin()

    def pause(self, on: bool = True) -> None:
        (self.control.pause if on else self.control.resume)()

    def abort(self, reason: str = "Abort pressed") -> None:
        self.control.abort(reason)

    def submit(self, decision) -> None:
        """The operator's answer to the proposal waiting in a supervised cycle."""
        self.queue_supervisor.submit(decision)

    # -- cycles ----------------------------------------------------------------------
    def refuse_cycle(self) -> str | None:
        """Why a cycle cannot start now (None: it can); checked before anything moves."""
        if self.latch.is_set():
            return f"stopped ({self.latch.reason}): resume first"
        if self.unreferenced:
            return (f"{', '.join(self.unreferenced)} not referenced (positions unknown since power-up): "
                    "Rig > Reference first")
        if self.frames is None:
            return (f"{', '.join(self.missing)} not calibrated at zoom {self.zoom:g}: calibrate "
                    f"{'it' if len(self.missing) == 1 else 'them'} first (Rig > Calibrate)")
        optics = self.rig.optics
        if optics is not None:
            now = optics.zoom()
            if not same_zoom(now, self.zoom):
                return (f"the optics are at zoom {now:.2f} but the calibrations are for zoom {self.zoom:g}: "
                        f"set the zoom to {self.zoom:g} (Devices) or calibrate at {now:.2f}")
        return None

    def cycle(self, seed: int | None = None, *, supervised: bool | None = None, supervisor=_OWN, exclude=None,
              test=None):
        """One cycle on what lies on the stage now; refused (nothing moved) when it cannot start.
        After a fault or an abort in the previous cycle the rig is recovered first, and the grippers
        go to their ready positions if they are not there; all of it under the cycle's control.
        ``exclude(candidate)``: a reason (truthy) not to choose it (a session's skip list).  ``test``: a
        :class:`~fibrobot_core.automation.force_tests.ForceTest` to run after the grasp."""
        why = self.refuse_cycle()
        if why is not None:
            self.events.refused.emit(why)
            raise CycleRefused(why)
        self._begin()
        if self.run is not None:
            self.run.cycle_recorder(seed if seed is not None else self.seed)
        chosen = self.supervisor if supervisor is _OWN else supervisor
        if supervised:
            chosen = self.queue_supervisor
        if test is not None:
            test.rig_compliance = self.rig_compliance  # (its load path's give subtracted from its curve)
        cycle = GraspCycle(self.bench, self.frames, self.mode, params=self.params, vision_params=self.vision_params,
                           control=self.control, events=self.events, supervisor=chosen,
                           recorder=_Recorder(self.events, self.run), prepare=self._before_cycle,
                           flat_fields=self.imaging.flat_fields(), exclude=exclude, test=test)
        if self.run is not None:
            self.run.record_params(cycle.vision_params)  # params/<hash>.toml: the result names the hash
        result = cycle.run()
        self._needs_recovery = result.outcome in ("fault", "aborted")
        if self._needs_recovery:
            self._at_ready = False
        if self.run is not None:
            self.run.record_cycle(result, seed=seed if seed is not None else self.seed)
        return result

    def _before_cycle(self) -> None:
        """Inside the cycle's handler: the recovery after a fault or a stop, the ready approach."""
        if self._needs_recovery:
            self.say("recovering first: the last procedure was stopped or faulted")
            for line in self._recover():
                self.say(f"recovery: {line}")
            self._needs_recovery = False
        if not self._at_ready:
            self._to_ready()

    def attempt_failed(self, seed: int | None, what: str, exc: BaseException) -> CycleResult:
        """An attempt that ended before its cycle could (e.g. the stage's reset for the next sample):
        recorded like a cycle, as a fault with its cause whole."""
        result = CycleResult(self.mode, "aborted" if isinstance(exc, Stopped) else "fault", f"{what}: {exc}",
                             safe_state=[], params_hash=params_hash(self.vision_params))
        if self.run is not None:
            self.run.cycle_recorder(seed)
            self.run.record_cycle(result, seed=seed)
        return result

    def detect(self, images=None):
        """Detect once: the stereo (or wet) analysis of the views now, without moving anything."""
        if self.frames is None:
            raise BadInputError(f"detection: {', '.join(self.missing)} not calibrated at zoom {self.zoom:g}: "
                                "calibrate first (Rig > Calibrate)")
        images = self.grab() if images is None else images
        t = time.perf_counter()
        found = detect(images, self.frames, self.mode, params=self.vision_params,
                       flat_fields=self.imaging.flat_fields(),
                       significant_bits=list(self.significant_bits))
        self.events.detection.emit(found, time.perf_counter() - t)
        return found

    def grab(self) -> list:
        """One frame of each camera (2D arrays, the cameras' order), exposed after the rig's last move
        settled, the views in sync (what a decision is made on; the live view takes ``grab_timed``)."""
        return [f.image for f in self.bench.views()]

    def grab_timed(self) -> tuple[list, float] | None:
        """(frames, monotonic time the first was delivered): a camera paces its grabs; None while a procedure
        takes its frames (the live view skips that tick)."""
        taken = self.bench.live_frames()
        if taken is None:
            return None
        frames, first = taken
        return [f.image for f in frames], first

    def recover(self) -> list[str]:
        """After a fault: reconnect lost controllers, reach the safe state, grippers back to ready.
        Returns what was done (for the log).  A fault or a stop on the way ends in the safe state."""
        self._begin()
        try:
            done = self._recover()
        except FibrobotError as exc:
            self._ended_badly("recovery", exc)
            raise
        self._needs_recovery = False
        return done

    def _recover(self) -> list[str]:
        self._check_not_stopped()
        done = []
        for name, ctl in self.rig.controllers.items():
            try:
                ctl.status(0)
            except FibrobotError:
                try:
                    lost = self.rig.reconnect(name)
                    done.append(f"{name}: reconnected" + (f"; channels {lost} lost their reference" if lost else ""))
                except (Disconnected, FibrobotError) as exc:
                    raise FibrobotError(f"{name}: cannot reconnect ({exc}): check the cable and the controller") \
                        from exc
        if self.frames is None:  # not calibrated: nothing can be checked, so nothing moves
            return done
        done += retract_to_safe_state(self.rig, self.checker, log=self.say)
        self._check_not_stopped()
        ready = ready_positions(self.rig, self.frames, self.checker, self.image_shape, self.params)
        run_phase(self.rig, self.checker, Phase("to ready", {g: ready[g] for g in NEEDED[self.mode]},
                                                self.params.approach_speed_um_s), control=self.control)
        return done

    # -- modes and runs --------------------------------------------------------------
    def set_mode(self, mode: str) -> None:
        """Another mode of the same rig (Fibrobot II: dry fiber and bond; the wet mode is Fibrobot I's):
        the calibrations it needs (the simulated rig calibrates a missing one, a real rig says which
        are missing), a fresh sample on the simulated rig, a new run folder (a run holds one mode)."""
        if mode not in NEEDED:
            raise BadInputError(f"mode must be one of {', '.join(NEEDED)}; got {mode!r}")
        if (mode == "wet") != (self.mode == "wet"):
            raise BadInputError(f"the {mode} mode runs on {'Fibrobot I' if mode == 'wet' else 'Fibrobot II'}, "
                                f"not on this rig ({self.profile.name}): restart with --mode {mode}")
        if mode == self.mode:
            return
        self._begin()
        missing = [n for n in NEEDED[mode] if n not in self.calibrations]
        calibrations = self.calibrations
        if missing and self.bench.simulated:
            calibrations = {**calibrations, **self._calibrate_simulated(missing)}
        self.mode = mode
        self._use(calibrations)
        self._at_ready = False
        self._prepare()
        if self.bench.simulated:
            self.new_sample()
        self.events.opened.emit(self.state())
        self.events.mode_changed.emit(mode)
        if self.run is not None and self.keep_runs:
            self.new_run()

    def use_run(self, run: RunFolder) -> None:
        """The cycles from now on go to ``run`` (a fresh run folder), its setup written first."""
        run.write_setup(profile=self.profile, calibrations=self.calibrations, params=self.params,
                        vision_params=self.vision_params, mode=self.mode)
        self.run = run
        self.say(f"run folder {run.folder}")

    def new_run(self) -> Path:
        """The current run folder closed (all of it on disk), a new one begun in the data folder."""
        old = self.run
        new = RunFolder(self.data.runs, self.mode)
        new.write_setup(profile=self.profile, calibrations=self.calibrations, params=self.params,
                        vision_params=self.vision_params, mode=self.mode)
        self.run = new
        if old is not None:
            old.close()
        self.events.run_started.emit(str(new.folder))
        self.say(f"new run folder {new.folder}" + (f" (the last one, {old.folder}, is closed)" if old else ""))
        return new.folder

    # -- heights measured (fibrobot_core.station.heights) --------------------------------
    def autofocus(self, zooms=None, params=None) -> dict:
        """The sample plane's focus found at each zoom (default: now) and kept in its imaging profile."""
        return heights.autofocus(self, zooms, params)

    def check_sensors(self, grippers=None):
        """The force sensors tared and checked against the rig's reference, the rig's compliance measured
        (:mod:`fibrobot_core.station.sensor_check`)."""
        return sensor_check.check_sensors(self, grippers)

    def touch_down(self, names=None, params=None) -> dict:
        """Each jaw lowered onto the glass to find its height; the cycles' heights from then on."""
        return heights.touch_down_all(self, names, params)

    # -- manual motion ----------------------------------------------------------------
    def jog(self, axis: str, step: float) -> None:
        """One axis by ``step`` (µm, or degrees for the rotary stage), through its soft limits."""
        self._check_not_stopped()
        self._axis(axis).move_by(step).wait(check=self._check_not_stopped)

    def move_to(self, axis: str, target: float) -> None:
        self._check_not_stopped()
        self._axis(axis).move_to(target).wait(check=self._check_not_stopped)

    def _axis(self, name: str):
        try:
            return self.rig.axes[name]
        except KeyError:
            raise BadInputError(f"no axis {name!r} on this rig; its axes: {', '.join(self.rig.axes)}") from None

    def gripper(self, name: str, open_: bool) -> None:
        self._check_not_stopped()
        g = self.rig.grippers.get(name)
        if g is None:
            raise BadInputError(f"no gripper {name!r} on this rig; its grippers: {', '.join(self.rig.grippers)}")
        if open_:
            g.open_to_um(self.params.opening_um).wait(check=self._check_not_stopped)
            return
        result = g.close().wait(check=self._check_not_stopped)
        self.say(f"gripper {result.describe()}")  # held, empty, or open loop: the operator sees which

    def positions(self) -> dict:
        return self.rig.positions()

    def connections(self) -> dict[str, bool]:
        states = {}
        for name, ctl in self.rig.controllers.items():
            try:
                ctl.status(0)
                states[name] = True
            except FibrobotError:
                states[name] = False
        return states

    def report_devices(self) -> None:
        """The connections and positions as events (the front ends' devices panel)."""
        self.events.connections.emit(self.connections())
        self.events.frame_counts.emit(self.bench.frame_counts())
        try:
            self.events.positions.emit(self.positions())
        except FibrobotError as exc:
            self.events.error.emit(f"positions: {exc}")

    def close(self) -> None:
        self.control.abort("the station is closing")
        self.latch.detach()
        try:
            self.bench.close()
        finally:
            if self.run is not None and self.keep_runs:
                self.run.close()


class _Recorder:
    """The cycle's recorder: frames and events to the station's events and the run folder, if any."""

    def __init__(self, events: StationEvents, run: RunFolder | None):
        self.events, self.run = events, run

    def event(self, doc: dict) -> None:
        if self.run is not None:
            self.run.event(doc)

    def frames(self, why: str, images, metadata: dict) -> None:
        self.events.frames_taken.emit(why, list(images))
        if self.run is not None:
            self.run.frames(why, images, metadata)
