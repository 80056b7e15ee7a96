"""The station's calibrations: where they come from, how they are checked, and a new one taken into use.

A mixin of :class:`~fibrobot_core.station.station.Station` (its attributes: ``mode``, ``zoom``,
``source``, ``store``, ``profile``, ``bench``, ``rig``, ``latch``, ``identity`` ...): the calibrations
come from ``calibration`` (a store folder or a file) if given, else from the rig's store in the data
folder; on the simulated rig a missing one is made and kept in that store (said), on a real rig it is
named so that the operator makes it.  A calibration that cannot be used is refused with what to do,
never replaced silently.
"""

from __future__ import annotations

from pathlib import Path

from fibrobot_core.automation.frames import RigFrames
from fibrobot_core.automation.heights import HeightsStore
from fibrobot_core.calibration.run import CalibrationRun, CalibrationSettings
from fibrobot_core.calibration.store import (
    CalibrationStore,
    calibration_document,
    calibration_from_document,
    check_calibration,
    load_calibration,
)
from fibrobot_core.errors import BadInputError
from fibrobot_core.hardware.referencing import manipulator_referenced
from fibrobot_core.zoom import same_zoom

NEEDED = {"wet": ("N", "S"), "dry-fiber": ("N", "S"), "bond": ("N", "S", "W")}


class CalibrationsInUse:
    def _calibrations(self, zoom: float) -> dict:
        needed = tuple(dict.fromkeys((*NEEDED[self.mode], *getattr(self, "also_needs", ()))))
        found = {}
        if self.source is not None:
            if self.source.is_file():
                cal = load_calibration(self.source)
                found[cal.manipulator] = cal
            elif self.source.is_dir():
                found = self._latest(CalibrationStore(self.source), zoom)
            else:
                raise BadInputError(f"calibration {self.source}: no such file or folder: give a calibration "
                                    "store folder or a calibration file")
        else:
            found = self._latest(self.store, zoom)
        for name, cal in found.items():
            problems = check_calibration(cal, zoom=zoom, profile_name=self.profile.name, **self._checks)
            if problems:
                raise BadInputError(f"calibration of {name}: {'; '.join(problems)}")
        missing = [n for n in needed if n not in found]
        if not missing:
            return found
        if self.source is not None:
            store = CalibrationStore(self.source) if self.source.is_dir() else None
            zooms = store.zooms() if store is not None else []
            raise BadInputError(f"calibration {self.source} has no calibration of {', '.join(missing)} at zoom "
                                f"{zoom:g}" + (f" (it holds zooms {', '.join(f'{z:g}' for z in zooms)}: choose one "
                                               "with --zoom)" if zooms else "")
                                + "; calibrate them (fibrobot calibrate) or give another --calibration")
        if not self.bench.simulated or getattr(self, "bring_up", False):
            if self.allow_uncalibrated:
                return found
            raise BadInputError(f"no calibration of {', '.join(missing)} at zoom {zoom:g} in {self.store.folder}: "
                                "run fibrobot calibrate for each first, or give --calibration")
        return {**found, **self._calibrate_simulated(missing)}

    def _latest(self, store: CalibrationStore, zoom: float) -> dict:
        out = {}
        for name in self.rig.manipulators:  # all that are calibrated: the others' bodies are checked too
            cal = store.latest(name, zoom=zoom, refuse_damaged=True)
            if cal is not None:
                out[name] = cal
        return out

    def _calibrate_simulated(self, names) -> dict:
        """The simulated rig calibrates what is missing (on its virtual clock), kept in the store."""
        clock = self.bench.clock
        paced = getattr(clock, "paced", False)
        if paced:
            clock.unpace()  # nobody watches a calibration grid: as fast as it computes
        out = {}
        try:
            for name in names:
                self._check_not_stopped()
                self.say(f"calibrating {name} on the simulated rig (zoom {self.zoom:g})")
                cal = CalibrationRun(self.bench, name, self.calibration_settings or CalibrationSettings(),
                                     centre_um=self.bench.simulation.calibration_start(name),
                                     cancel=self.latch).run()
                doc = calibration_document(cal, profile=self.profile,
                                           referenced=manipulator_referenced(self.rig, name))
                path = self.store.save(doc)
                out[name] = calibration_from_document(doc, path)
                self.say(f"calibration of {name} kept in {path}")
        finally:
            if paced:
                clock.pace()
        return out

    def _use(self, calibrations: dict) -> None:
        skips = getattr(self, "skips", None)
        if skips is not None and getattr(self, "calibrations", None) is not calibrations:
            # (the skipped targets' places are in the frame of the calibrations they were seen with)
            self.clear_skips("cleared: other calibrations in use")
        self.calibrations = calibrations
        self.missing = [n for n in NEEDED[self.mode] if n not in calibrations]
        touch_downs = HeightsStore(self.store.folder).load()  # the glass measured (fibrobot touch-down)
        self.frames = None if self.missing else RigFrames.from_calibrations(calibrations, self.profile, touch_downs)
        guessed = [] if self.frames is None else self.frames.guessed
        if guessed:
            how = sorted({self.frames[n].glass_source for n in guessed})
            warning = (f"glass height of {', '.join(guessed)} not measured (guessed from the "
                       f"{' and the '.join(how)}): the jaws may land too low or too high; touch down first "
                       "(fibrobot touch-down)")
            if self.bench.simulated and not getattr(self, "bring_up", False):
                self.say(f"{warning}; the simulated rig touches down now")
            else:
                self.events.error.emit(warning)

    def use_calibration(self, path) -> None:
        """A new calibration of one manipulator (e.g. just made in the wizard) used from the next cycle
        on: checked against this rig and zoom first, then the frames rebuilt and the grippers sent back
        to their ready positions under the new mapping.  One made at another zoom moves the cycles to
        that zoom when the store holds the mode's other calibrations at it too; otherwise it stays
        stored and the ones in use are kept (said).  A run folder holds the calibrations its cycles
        used: the next cycles go to a new one."""
        cal = load_calibration(path)
        store = CalibrationStore(Path(path).parent)
        zoom, others = self.zoom, self.calibrations
        if cal.zoom is not None and not same_zoom(cal.zoom, self.zoom):
            zoom = float(cal.zoom)
            others = {n: c for n in self.rig.manipulators if n != cal.manipulator
                      and (c := store.latest(n, zoom=zoom, refuse_damaged=True)) is not None}
            lacking = [n for n in NEEDED[self.mode] if n != cal.manipulator and n not in others]
            if lacking:
                raise BadInputError(f"calibration of {cal.manipulator} at {zoom:g}X is saved; the cycles keep "
                                    f"the {self.zoom:g}X calibrations until {', '.join(lacking)} "
                                    f"{'is' if len(lacking) == 1 else 'are'} calibrated at {zoom:g}X too")
        problems = check_calibration(cal, zoom=zoom, profile_name=self.profile.name, **self._checks)
        for other in (others.values() if not same_zoom(zoom, self.zoom) else ()):
            problems += check_calibration(other, zoom=zoom, profile_name=self.profile.name, **self._checks)
        if problems:
            raise BadInputError(f"calibration of {cal.manipulator}: {'; '.join(problems)}; "
                                "the one in use is kept")
        calibrations = {**others, cal.manipulator: cal}
        missing = [n for n in NEEDED[self.mode] if n not in calibrations]
        # (the frames are made before anything changes: a calibration they refuse changes nothing)
        if not missing:
            RigFrames.from_calibrations(calibrations, self.profile)
        self._begin()
        self.zoom = zoom
        self._use(calibrations)
        self._at_ready = False
        self._prepare()
        self.imaging.apply_zoom_profile()  # the calibration's lights and focus undone: the zoom's imaging again
        self.imaging.report(self.zoom)
        self.events.opened.emit(self.state())
        if self.run is not None and self.keep_runs:
            self.new_run()
        self.say(f"calibration of {cal.manipulator} in use: {path}")

