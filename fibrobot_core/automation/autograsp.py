"""Unattended grasp cycles on fresh simulated scenes (``fibrobot autograsp``).

Each cycle gets a newly generated sample on the same simulated rig (same
cameras, so one calibration serves the whole run): it is detected, one
graspable target is attempted, and the outcome recorded.  Scenes in which
nothing is judged graspable are counted and skipped.  The run stops when
``trials`` targets have been attempted.

The wet mode runs on Fibrobot I (one top camera), the others on
Fibrobot II.  Calibrations: ``calibration`` (a store folder or file), else
the simulated rig is calibrated first and the result kept in the run
folder's ``calibrations/``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fibrobot_core.automation.control import SequenceControl
from fibrobot_core.automation.frames import RigFrames
from fibrobot_core.automation.imaging_profile import ZOOM_TOLERANCE
from fibrobot_core.automation.motion import MotionParams, Phase, run_phase
from fibrobot_core.automation.sequence import GraspCycle, SequenceEvents, ready_positions
from fibrobot_core.errors import BadInputError, FibrobotError

SCHEMA_VERSION = 1
RIG_SEED = 0  # the simulated rig's cameras (their small misalignments): fixed, so calibrations carry over
RESOURCES = Path(__file__).resolve().parents[2] / "resources" / "rigs"
DEFAULT_PROFILES = {"wet": RESOURCES / "fibrobot1_sim.toml", "dry-fiber": RESOURCES / "fibrobot2_sim.toml",
                    "bond": RESOURCES / "fibrobot2_sim.toml"}
NEEDED = {"wet": ("N", "S"), "dry-fiber": ("N", "S"), "bond": ("N", "S", "W")}
DEFAULT_ZOOM = 2.0
_OWN = object()  # "this run's own" (supervisor), where None means none


def make_scene(mode: str, seed: int):
    """The default scene mix of each mode."""
    if mode == "wet":
        from fibrobot_core.sim.scene import random_fiber_scene

        return random_fiber_scene(seed, n_fibers=8, field_um=(4000.0, 3400.0), length_um=(1000.0, 2600.0),
                                  min_gap_um=200.0)
    from fibrobot_core.sim.dry_scene import random_dry_scene

    if mode == "dry-fiber":
        return random_dry_scene(seed, n_bonds=0, n_fibers=7, n_debris=4)
    # bonds of fibers long enough to hold on both sides (SPEC 6.4: d_a 500 µm from the other
    # fiber, d_e 100 µm beyond): the lengths of short softwood fibers, as far as the view allows
    for attempt in range(20):  # a layout that does not fit is drawn again (deterministically)
        try:
            return random_dry_scene(seed + 100_000 * attempt, n_bonds=2, n_fibers=1, n_debris=3,
                                    length_um=(1500.0, 3000.0))
        except RuntimeError:
            continue
    raise RuntimeError(f"no bond scene fits the field for seed {seed}")


@dataclass
class CycleRow:
    seed: int
    outcome: str
    cause: str | None
    cycle_s: float
    compute_s: float
    result: object = field(repr=False, default=None)

    def to_dict(self) -> dict:
        return {"seed": self.seed, "outcome": self.outcome, "cause": self.cause, "cycle_s": round(self.cycle_s, 3),
                "compute_s": round(self.compute_s, 4)}


def cause_key(result) -> str:
    """A short, countable name of why a cycle failed."""
    cause = result.cause or result.outcome
    if result.judge:
        failed = sorted({f"{j['gripper']} {j['failed']}" for j in result.judge if not j["holds"]})
        if failed and result.outcome == "failure" and "did not" in cause:
            return ("bond not broken" if "bond" in cause else "not lifted") + ": " + ", ".join(failed)
    for short in ("did not come up", "did not break", "lost the target", "outside the rotary",
                  "would come within", "below the glass", "keep-out", "soft limits"):
        if short in cause:
            return short
    if result.outcome == "fault":
        return "fault: " + cause.split(":", 1)[0]
    return cause.split(";")[0][:80]


class Autograsp:
    """The bench, its calibrations and the loop of cycles (usable from the GUI too)."""

    def __init__(self, mode: str, *, profile=None, zoom: float = DEFAULT_ZOOM, calibration=None, run=None,
                 progress=None, params: MotionParams = MotionParams(), supervisor=None,
                 control: SequenceControl | None = None, events: SequenceEvents | None = None, realtime=False,
                 calibration_settings=None, allow_uncalibrated: bool = False):
        """On a real rig (a profile naming real devices) the cycles work on the sample that lies on the
        holder and nothing moves when it opens.  ``allow_uncalibrated`` (the application on a real rig):
        opens without the calibrations the mode needs (``frames`` None, ``missing`` names them) so
        that they can be made; cycles are refused until they are there."""
        from fibrobot_core.hardware.profile import load_profile
        from fibrobot_core.station.bench import open_bench

        if mode not in NEEDED:
            raise BadInputError(f"mode must be one of {', '.join(NEEDED)}; got {mode!r}")
        self.mode, self.params, self.supervisor = mode, params, supervisor
        self.zoom = float(zoom)  # the zoom the calibrations hold for
        self.progress = progress or (lambda message: None)
        self.control = control or SequenceControl()
        self.events = events or SequenceEvents()
        self.run = run
        self.calibration_settings = calibration_settings
        self._last = None
        self.profile = profile if profile is not None and not isinstance(profile, (str, Path)) else \
            load_profile(profile or DEFAULT_PROFILES[mode])
        if mode == "wet" and self.profile.layout != "top":
            raise BadInputError("the wet mode runs on Fibrobot I's top camera: use a rig profile with layout = \"top\"")
        if mode != "wet" and self.profile.layout != "stereo":
            raise BadInputError(f"the {mode} mode needs Fibrobot II's two tilted cameras (layout = \"stereo\")")
        self.bench = open_bench(self.profile, zoom=zoom, seed=RIG_SEED, scene=make_scene(mode, 0),
                                realtime=realtime)
        self.allow_uncalibrated = allow_uncalibrated
        self._at_ready = False  # the grippers waiting at their ready positions (a real rig: before a cycle)
        try:
            self.calibrations = self._calibrations(calibration, zoom)
            self.missing = [n for n in NEEDED[mode] if n not in self.calibrations]
            self.frames = None if self.missing else RigFrames.from_calibrations(self.calibrations, self.profile)
            self._prepare()
        except BaseException:
            self.bench.close()
            raise
        if self.run is not None:
            self.run.write_setup(profile=self.profile, calibrations=self.calibrations, params=params, mode=mode)

    def _calibrations(self, source, zoom: float) -> dict:
        from fibrobot_core.calibration.store import CalibrationStore, check_calibration, load_calibration

        needed = NEEDED[self.mode]
        wanted = [m for m in self.bench.rig.manipulators]  # all that are calibrated: the others' bodies are checked too
        found = {}
        if source is not None:
            path = Path(source)
            if path.is_file():
                cal = load_calibration(path)
                found[cal.manipulator] = cal
            else:
                store = CalibrationStore(path)
                for name in wanted:
                    cal = store.latest(name, zoom=zoom)
                    if cal is not None:
                        found[name] = cal
            for name, cal in found.items():
                problems = check_calibration(cal, zoom=zoom, profile_name=self.profile.name)
                if problems:
                    raise BadInputError(f"calibration of {name} ({cal.path}): {'; '.join(problems)}")
        missing = [n for n in needed if n not in found]
        if missing and not self.bench.simulated and self.allow_uncalibrated:
            return found
        if missing and not self.bench.simulated:
            raise BadInputError(f"no calibration of {', '.join(missing)} at zoom {zoom:g}: run fibrobot calibrate "
                                "for each first, or give --calibration")
        if missing:
            found.update(self._calibrate(missing))
        return found

    def _calibrate(self, names) -> dict:
        from fibrobot_core.calibration.run import CalibrationRun, CalibrationSettings
        from fibrobot_core.calibration.store import CalibrationStore, calibration_document, calibration_from_document

        folder = (self.run.folder / "calibrations") if self.run is not None else None
        store = CalibrationStore(folder) if folder is not None else None
        out = {}
        for name in names:
            self.progress(f"calibrating {name} on the simulated rig")
            centre = self.bench.simulation.calibration_start(name)
            cal = CalibrationRun(self.bench, name, self.calibration_settings or CalibrationSettings(),
                                 centre_um=centre).run()
            doc = calibration_document(cal, profile=self.profile)
            path = store.save(doc) if store is not None else None
            out[name] = calibration_from_document(doc, path)
        return out

    def _prepare(self) -> None:
        """Lights for imaging, the sample in focus, the stage at 0, grippers waiting at their ready positions
        (on a real rig: before the first cycle, not as the application opens; uncalibrated: not at all)."""
        rig = self.bench.rig
        rig.calibration_light.set_intensity_percent(0.0)
        rig.backlight.set_intensity_percent(100.0)
        self.image_shape = self.bench.cameras[0].grab().image.shape
        if self.frames is None:
            self.checker = None
            return
        self.checker = GraspCycle(self.bench, self.frames, self.mode, params=self.params).checker
        if self.bench.simulated:
            from fibrobot_core.sim.rig import SAMPLE_HEIGHT_UM

            sim = self.bench.simulation
            rig.optics.move_focus(sim.focus.steps_for_plane(SAMPLE_HEIGHT_UM))
            sim._optics_settle()
            self._to_ready()

    def _to_ready(self) -> None:
        rig = self.bench.rig
        # every calibrated gripper waits outside the view, also those this mode does not use
        ready = ready_positions(rig, self.frames, self.checker, self.image_shape, self.params)
        current = self.checker.current_positions()
        up = {g: self.checker.glass_safe_position(g, current[g]) for g in ready}
        run_phase(rig, self.checker, Phase("up", up, self.params.approach_speed_um_s))
        run_phase(rig, self.checker, Phase("to ready", ready, self.params.approach_speed_um_s))
        for g in NEEDED[self.mode]:
            rig.grippers[g].open_to_um(self.params.opening_um).wait()
        self._park_uncalibrated()
        self._at_ready = True

    def _park_uncalibrated(self) -> None:
        """A manipulator without a calibration cannot be checked against the others:
        it goes up and back to the calibration's parking position, out of the way."""
        from fibrobot_core.calibration.run import CalibrationSettings

        rig = self.bench.rig
        park = CalibrationSettings().park_um
        for name, m in rig.manipulators.items():
            if name in self.frames:
                continue
            self.progress(f"{name} is not calibrated: parked at {park} µm (its own frame), out of the way")
            x, y, z = m.position_um()
            m.z.move_to_um(max(z, park[2])).wait()
            for st in m.move_to_um((park[0], park[1], max(z, park[2]))):
                st.wait()

    def new_sample(self, seed: int) -> None:
        """A fresh generated sample on the stage, the stage turned back to 0."""
        if not self.bench.simulated:
            raise BadInputError("a real rig's sample is the one on the holder: place the next one, then auto-grasp")
        self.bench.simulation.load_scene(make_scene(self.mode, seed), seed=seed)
        rotary = self.bench.rig.rotary
        if rotary is not None and abs(rotary.angle_deg()) > 1e-3:
            rotary.move_to_deg(0.0).wait()

    def recover(self) -> list[str]:
        """After a fault: reconnect lost controllers, reach the safe state, grippers back to ready.
        Returns what was done (for the log)."""
        from fibrobot_core.automation.motion import retract_to_safe_state
        from fibrobot_core.errors import Disconnected

        rig, done = self.bench.rig, []
        for name, ctl in rig.controllers.items():
            try:
                ctl.status(0)
            except FibrobotError:
                try:
                    lost = ctl.reconnect()
                    done.append(f"{name}: reconnected" + (f"; channels {lost} lost their reference" if lost else ""))
                except (Disconnected, FibrobotError) as exc:
                    raise FibrobotError(f"{name}: cannot reconnect ({exc}): check the cable and the controller") \
                        from exc
        if self.frames is None:  # not calibrated: nothing can be checked, so nothing moves
            return done
        done += retract_to_safe_state(rig, self.checker)
        ready = ready_positions(rig, self.frames, self.checker, self.image_shape, self.params)
        run_phase(rig, self.checker, Phase("to ready", {g: ready[g] for g in NEEDED[self.mode]},
                                           self.params.approach_speed_um_s))
        return done

    def cycle(self, seed: int | None = None, *, supervisor=_OWN, recorder=None, vision_params=None):
        """One cycle on what lies on the stage now (after recovering from a fault in the previous one).
        ``supervisor`` (default: this run's), ``recorder`` (default: the run folder) and ``vision_params``
        are for callers such as the application, which shows the frames as they are taken."""
        if self._last is not None and self._last.outcome in ("fault", "aborted"):
            for line in self.recover():
                self.progress(f"recovery: {line}")
        if self.frames is None:
            raise BadInputError(f"{', '.join(self.missing)} not calibrated at zoom {self.zoom:g}: calibrate "
                                f"{'it' if len(self.missing) == 1 else 'them'} first (Rig > Calibrate)")
        self.check_zoom()
        if not self._at_ready:
            self._to_ready()
        self.control.reset()
        if self.run is not None:
            self.run.cycle_recorder(seed)  # the next cycle number for its frames and events
        cycle = GraspCycle(self.bench, self.frames, self.mode, params=self.params, vision_params=vision_params,
                           control=self.control, events=self.events,
                           supervisor=self.supervisor if supervisor is _OWN else supervisor,
                           recorder=self.run if recorder is None else recorder)
        result = cycle.run()
        self._last = result
        if self.run is not None:
            self.run.record_cycle(result, seed=seed)
        return result

    def use_calibration(self, cal, store=None) -> None:
        """A new calibration of one manipulator (e.g. just made in the wizard) used from the next cycle
        on: checked against this rig and zoom first, then the frames rebuilt and the grippers sent back
        to their ready positions under the new mapping.  One made at another zoom (the wizard can
        zoom first) moves the cycles to that zoom when ``store`` holds the mode's other calibrations
        at it too; otherwise it stays stored and the ones in use are kept (said)."""
        from fibrobot_core.calibration.store import check_calibration

        zoom, others = self.zoom, self.calibrations
        if cal.zoom is not None and abs(cal.zoom - self.zoom) > ZOOM_TOLERANCE * self.zoom:
            zoom = float(cal.zoom)
            others = {n: c for n in self.bench.rig.manipulators if n != cal.manipulator and store is not None
                      and (c := store.latest(n, zoom=zoom)) is not None}
            lacking = [n for n in NEEDED[self.mode] if n != cal.manipulator and n not in others]
            if lacking:
                raise BadInputError(f"calibration of {cal.manipulator} at {zoom:g}X is saved; the cycles keep "
                                    f"the {self.zoom:g}X calibrations until {', '.join(lacking)} "
                                    f"{'is' if len(lacking) == 1 else 'are'} calibrated at {zoom:g}X too")
        problems = check_calibration(cal, zoom=zoom, profile_name=self.profile.name)
        for other in (others.values() if zoom != self.zoom else ()):
            problems += check_calibration(other, zoom=zoom, profile_name=self.profile.name)
        if problems:
            raise BadInputError(f"calibration of {cal.manipulator} ({cal.path}): {'; '.join(problems)}; "
                                "the one in use is kept")
        calibrations = {**others, cal.manipulator: cal}
        missing = [n for n in NEEDED[self.mode] if n not in calibrations]
        # (the frames are made before anything changes: a calibration they refuse changes nothing)
        frames = None if missing else RigFrames.from_calibrations(calibrations, self.profile)
        self.calibrations, self.frames, self.missing, self.zoom = calibrations, frames, missing, zoom
        self._at_ready = False
        self._prepare()

    def set_mode(self, mode: str) -> None:
        """Another mode of the same rig (Fibrobot II: dry fiber and bond; the wet mode is Fibrobot I's):
        the calibrations it needs (the simulated rig calibrates a missing one, a real rig says which
        are missing), then the grippers it uses to their ready positions (a real rig: before its
        first cycle)."""
        if mode not in NEEDED:
            raise BadInputError(f"mode must be one of {', '.join(NEEDED)}; got {mode!r}")
        if (mode == "wet") != (self.mode == "wet"):
            raise BadInputError(f"the {mode} mode runs on {'Fibrobot I' if mode == 'wet' else 'Fibrobot II'}, "
                                f"not on this rig ({self.profile.name}): restart with --mode {mode}")
        if mode == self.mode:
            return
        missing = [n for n in NEEDED[mode] if n not in self.calibrations]
        if missing and self.bench.simulated:
            self.calibrations = {**self.calibrations, **self._calibrate(missing)}
        self.mode = mode
        self.missing = [n for n in NEEDED[mode] if n not in self.calibrations]
        self.frames = None if self.missing else RigFrames.from_calibrations(self.calibrations, self.profile)
        self._at_ready = False
        self._prepare()

    def check_zoom(self) -> None:
        """Refuse to run on calibrations made at another zoom than the optics' (an operator may have
        zoomed in to look closer): every pixel-to-µm mapping would be wrong."""
        optics = self.bench.rig.optics
        if optics is None:
            return
        now = optics.zoom()
        if abs(now - self.zoom) > ZOOM_TOLERANCE:
            raise BadInputError(f"the optics are at zoom {now:.2f} but the calibrations are for zoom {self.zoom:g}: "
                                f"set the zoom to {self.zoom:g} (Devices) or calibrate at {now:.2f}")

    def trials(self, n: int, *, seed: int = 0, max_scenes: int | None = None, before_cycle=None) -> dict:
        if not self.bench.simulated:
            raise BadInputError(f"rig profile {self.profile.source} names real devices: unattended trials on "
                                "generated scenes run on the simulated rig only")
        rows, scenes, objects, graspable = [], 0, 0, 0
        max_scenes = max_scenes or 5 * n + 10
        attempted = 0
        k = 0
        while attempted < n and scenes < max_scenes:
            s = seed + k
            k += 1
            self.new_sample(s)
            if before_cycle is not None:
                before_cycle(s)
            result = self.cycle(s)
            scenes += 1
            objects += result.objects
            graspable += result.graspable
            row = CycleRow(s, result.outcome, result.cause, result.cycle_s, result.compute_s, result)
            if result.outcome == "nothing":
                self.progress(f"scene {s}: nothing graspable ({result.objects} objects), skipped")
                continue
            attempted += 1
            rows.append(row)
            self.progress(f"scene {s}: {result.outcome}{'' if not result.cause else ' - ' + result.cause} "
                          f"({result.cycle_s:.1f} s, compute {result.compute_s:.2f} s) [{attempted}/{n}]")
        return self.report(rows, scenes, objects, graspable, n)

    def report(self, rows, scenes, objects, graspable, trials) -> dict:
        successes = sum(r.outcome == "success" for r in rows)
        failures: dict[str, int] = {}
        for r in rows:
            if r.outcome != "success":
                key = cause_key(r.result)
                failures[key] = failures.get(key, 0) + 1
        return {
            "schema_version": SCHEMA_VERSION, "mode": self.mode, "trials": trials, "scenes": scenes,
            "graspable_fraction": round(graspable / objects, 4) if objects else 0.0,
            "success_rate": round(successes / len(rows), 4) if rows else 0.0,
            "successes": successes, "failures": failures,
            "mean_cycle_s": round(float(np.mean([r.cycle_s for r in rows])), 3) if rows else 0.0,
            "mean_compute_s": round(float(np.mean([r.compute_s for r in rows])), 4) if rows else 0.0,
            "cycles": [r.to_dict() for r in rows],
        }

    def close(self) -> None:
        self.bench.close()


def run_autograsp(mode: str, trials: int, *, seed: int = 0, profile=None, run=None, calibration=None,
                  zoom: float = DEFAULT_ZOOM, progress=None) -> dict:
    t0 = time.perf_counter()
    auto = Autograsp(mode, profile=profile, zoom=zoom, calibration=calibration, run=run, progress=progress)
    try:
        report = auto.trials(trials, seed=seed)
    except FibrobotError:
        raise
    finally:
        auto.close()
    report["wall_s"] = round(time.perf_counter() - t0, 2)
    return report
