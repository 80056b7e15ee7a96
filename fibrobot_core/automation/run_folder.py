"""The run folder: what each run of the application or the CLI leaves behind.

``<base>/<YYYYmmddTHHMMSS>_<mode>/`` holds::

    run.json            what ran: mode, rig, command, software version, start time
    rig_profile.toml    the rig profile in force (a copy)
    params.json         the parameter tree the run began with (motion, and the rest as "vision"), and its hash
    params/<hash>.toml  every parameter tree a cycle ran with, by its hash (each cycle's result names its
                        params_hash; the panel's or a preset's change mid-run adds a file)
    calibrations/       the calibrations in force (one JSON document each)
    events.jsonl        every event, one JSON object a line, flushed as it happens
    cycles.jsonl        each cycle's result
    frames/             the frames each decision was made on: c0001_01_detect_camera-1.tiff, ...
                        (TIFF with the metadata as JSON in the ImageDescription: exposure,
                        zoom, stage and manipulator positions, time)

and ``<base>/record.sqlite`` is the measurement record shared by the runs
(:mod:`~fibrobot_core.automation.record`).  ``replay_run`` re-makes a run's
decisions offline from its frames, calibrations and parameters.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import io
import json
import os
import re
import sys
from pathlib import Path

import numpy as np

from fibrobot_core import __version__
from fibrobot_core.automation.frames import RigFrames
from fibrobot_core.automation.motion import MotionParams
from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.automation.run_params import RunParams, as_run_params, params_hash, params_toml, with_motion
from fibrobot_core.automation.targets import detect
from fibrobot_core.calibration.store import MAX_CALIBRATION_BYTES, calibration_from_document
from fibrobot_core.errors import BadInputError
from fibrobot_core.files import json_text, read_json, safe_file_part, write_bytes_atomically, write_text_atomically
from fibrobot_core.hardware.profile import load_profile
from fibrobot_core.params import load_params
from fibrobot_core.vision.frames import read_image

SCHEMA_VERSION = 1


def _jsonable(x):
    if dataclasses.is_dataclass(x):
        return {f.name: _jsonable(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, set)):
        return [_jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    return x


class RunFolder:
    def __init__(self, base: str | Path, mode: str, *, record: MeasurementRecord | None = None):
        base = Path(base)
        stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%dT%H%M%S")
        folder = base / f"{stamp}_{mode}"
        n = 1
        while folder.exists():
            n += 1
            folder = base / f"{stamp}_{mode}_{n}"
        # the record first: one that cannot be used (damaged, not a record) leaves no run folder behind
        self.record = record if record is not None else MeasurementRecord(base / "record.sqlite")
        try:
            (folder / "frames").mkdir(parents=True)
        except OSError as exc:
            self.record.close()
            raise BadInputError(f"cannot make the run folder {folder}: {exc.strerror or exc}") from exc
        self.folder, self.mode = folder, mode
        self._events = open(folder / "events.jsonl", "a", encoding="utf-8")
        self._cycles = open(folder / "cycles.jsonl", "a", encoding="utf-8")
        self.cycle_number = 0
        self.run_id = self.record.start_run(mode=mode, folder=str(folder))
        self._frame_count = 0
        self.sample_metadata: dict = {}  # the sample's, as entered for the run: stored with every test

    def write_setup(self, *, profile, calibrations: dict, params, mode: str, vision_params=None) -> None:
        write_text_atomically(self.folder / "run.json", json.dumps({
            "schema_version": SCHEMA_VERSION, "mode": mode, "started": dt.datetime.now(dt.UTC).isoformat(),
            "rig": profile.name, "rig_profile": str(profile.source), "fibrobot": __version__,
            "command": sys.argv, "record": str(self.record.path), "run_id": self.run_id}, indent=1))
        source = Path(str(profile.source))
        if source.is_file():
            write_text_atomically(self.folder / "rig_profile.toml", source.read_text(encoding="utf-8"))
        tree = as_run_params(vision_params)  # the whole tree, ``params`` (the MotionParams) its motion
        if isinstance(params, MotionParams):
            tree = with_motion(tree, params)
        write_text_atomically(self.folder / "params.json", json.dumps(
            {"motion": _jsonable(tree.motion), "vision": _jsonable(tree), "hash": self.record_params(tree)},
            indent=1))
        (self.folder / "calibrations").mkdir(exist_ok=True)
        for name, cal in calibrations.items():  # named by the manipulator the station holds it for, checked
            file_name = safe_file_part(name, "manipulator") + ".json"
            write_text_atomically(self.folder / "calibrations" / file_name, json_text(cal.document, indent=1))

    def record_params(self, params) -> str:
        """``params/<hash>.toml`` written for the tree ``params`` unless it is there already; its hash."""
        digest = params_hash(params)
        path = self.folder / "params" / f"{digest}.toml"
        if not path.is_file():
            path.parent.mkdir(exist_ok=True)
            write_text_atomically(path, params_toml(params))
        return digest

    # -- during the run -------------------------------------------------------
    def event(self, doc: dict) -> None:
        self._events.write(json_text(_jsonable({"cycle": self.cycle_number, **doc})) + "\n")
        self._events.flush()  # in the OS's hands: survives the process being killed

    def cycle_recorder(self, seed=None) -> RunFolder:
        self.cycle_number += 1
        self._frame_count = 0
        return self

    def frames(self, why: str, images, metadata: dict) -> None:
        import tifffile

        tag = re.sub(r"[^a-z0-9]+", "-", why.lower()).strip("-")
        self._frame_count += 1
        for k, image in enumerate(images):
            name = f"c{self.cycle_number:04d}_{self._frame_count:02d}_{tag}_camera-{k + 1}.tiff"
            meta = {"cycle": self.cycle_number, "decision": why, "camera": k + 1, **_jsonable(metadata)}
            encoded = io.BytesIO()
            tifffile.imwrite(encoded, image, description=json.dumps(meta), metadata=None)
            write_bytes_atomically(self.folder / "frames" / name, encoded.getvalue())
        self.event({"event": "frames", "decision": why, "files": len(images)})

    def record_cycle(self, result, *, seed=None) -> None:
        if result.test is not None:
            self._write_test(result)
        self._cycles.write(json_text(_jsonable({"cycle": self.cycle_number, "seed": seed, **result.to_dict()}))
                           + "\n")
        self._cycles.flush()
        os.fsync(self._cycles.fileno())
        if result.outcome != "nothing":
            self.record.add(self.run_id, self.cycle_number, result, seed=seed)

    def _write_test(self, result) -> None:
        """The test's curve as ``tests/c<cycle>_<kind>.h5`` (linked from the record and cycles.jsonl)."""
        from fibrobot_core.automation.test_curves import write_curve

        test = result.test
        test["metadata"] = dict(self.sample_metadata)
        if result.test_curve is not None:
            relative = Path("tests") / f"c{self.cycle_number:04d}_{test['kind']}.h5"
            write_curve(self.folder / relative, result.test_curve,
                        attrs={"kind": test["kind"], "cycle": self.cycle_number, "run_id": self.run_id,
                               "params": test.get("params"), "result": {k: v for k, v in test.items()
                                                                        if k not in ("params", "metadata")},
                               "metadata": test["metadata"]})
            test["curve_file"] = str(relative)

    def record_sensor_check(self, check: dict) -> Path:
        """A sensor check made for this run: ``sensor_checks/<time>.json``, and a row in the record."""
        stamp = re.sub(r"[^0-9TZ]", "", str(check["created"]).replace("+00:00", "Z"))
        path = write_text_atomically(self.folder / "sensor_checks" / f"{stamp}.json", json.dumps(check, indent=1))
        self.record.add_sensor_check(self.run_id, check)
        self.event({"event": "sensor check", "file": str(path.relative_to(self.folder))})
        return path

    def write_sample_metadata(self, metadata: dict) -> None:
        """The sample's metadata for this run (``sample.json``; each test stores it too)."""
        self.sample_metadata = dict(metadata)
        write_text_atomically(self.folder / "sample.json", json.dumps(self.sample_metadata, indent=1))

    def close(self) -> None:
        for f in (self._events, self._cycles):
            try:
                f.close()
            except OSError:
                pass
        self.record.close()


def read_frame_metadata(path: str | Path) -> dict:
    import tifffile

    with tifffile.TiffFile(path) as tif:
        return json.loads(tif.pages[0].description)


def recorded_zoom(path: str | Path) -> float | None:
    """The zoom a run folder's frame records (its TIFF metadata); None for any other image."""
    if Path(path).suffix.lower() not in (".tif", ".tiff"):
        return None
    try:
        zoom = read_frame_metadata(path).get("zoom")
    except (OSError, ValueError, AttributeError, IndexError):  # not one of ours: no JSON description
        return None
    return float(zoom) if isinstance(zoom, (int, float)) and zoom > 0 else None


def _run_params_of(folder: Path, digest: str | None) -> RunParams | None:
    """The tree a cycle ran with (``params/<hash>.toml``); None (the defaults) for a run folder
    older than the parameter files."""
    if digest is None or not re.fullmatch(r"[0-9a-f]{12}", digest):
        return None
    path = folder / "params" / f"{digest}.toml"
    return load_params(RunParams, path) if path.is_file() else None


def replay_run(folder: str | Path, params: RunParams | None = None) -> list[dict]:
    """Re-make each cycle's detection offline from the run's frames, with the
    run's calibrations and parameters; per cycle: the logged and the replayed
    counts of objects and graspable targets, and whether the chosen target
    is graspable again (each cycle with the parameter tree it ran with: the hash its
    detection logged, ``params/<hash>.toml``; ``params``: this tree for every cycle instead, to see
    what other rules would have decided) (none: the run has no detection frames, nothing to
    replay)."""
    folder = Path(folder)
    run = read_json(folder / "run.json", "run description")
    profile = load_profile(folder / "rig_profile.toml") if (folder / "rig_profile.toml").is_file() else \
        load_profile(run.get("rig_profile"))
    cals = {p.stem: calibration_from_document(read_json(p, "calibration", max_bytes=MAX_CALIBRATION_BYTES), p)
            for p in sorted((folder / "calibrations").glob("*.json"))}
    frames = RigFrames.from_calibrations(cals, profile)
    logged: dict[int, dict] = {}
    try:
        events = (folder / "events.jsonl").read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise BadInputError(f"cannot read the event log of run folder {folder}: {exc.strerror or exc}") from exc
    for line in events:
        try:
            e = json.loads(line)
        except (json.JSONDecodeError, RecursionError):
            continue  # a last line cut short by a crash
        if not isinstance(e, dict) or not isinstance(e.get("cycle", 0), int):
            continue
        c = logged.setdefault(e.get("cycle", 0), {})
        if e.get("event") == "detected" and isinstance(e.get("params_hash"), str):
            c.setdefault("params_hash", e["params_hash"])
        if e.get("event") == "detected" and "detected" not in c:
            c["detected"] = (e.get("objects"), e.get("graspable"))
        if e.get("event") == "chosen" and "chosen" not in c:
            c["chosen"] = e.get("target")
    out = []
    for cycle in sorted(k for k in logged if k):
        first = sorted((folder / "frames").glob(f"c{cycle:04d}_*_detect_camera-1.tiff"))
        if not first:
            continue
        paths = sorted((folder / "frames").glob(first[0].name.replace("camera-1.tiff", "camera-*.tiff")))
        if not paths:
            continue
        images = [read_image(p) for p in paths]
        tree = params if params is not None else _run_params_of(folder, logged[cycle].get("params_hash"))
        d = detect(images, frames, run["mode"], params=tree)
        ids = [c.entry["id"] for c in d.candidates]
        rec = logged[cycle]
        out.append({"cycle": cycle, "logged": rec.get("detected"), "replayed": (d.objects, len(d.candidates)),
                    "chosen": rec.get("chosen"), "chosen_graspable_again": rec.get("chosen") in ids
                    if rec.get("chosen") is not None else None})
    return out
