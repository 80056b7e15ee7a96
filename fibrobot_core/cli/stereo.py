"""``fibrobot analyze --mode dry-fiber|bond --calibration CAL IMG1 IMG2 ...``
(or ``--camera-matrices M.json``): stereo pairs to 3D.

JSON (schema_version 1)::

    {"schema_version": 1, "frame": "N" | "camera-matrices",
     "pairs": [{"images": [IMG1, IMG2], "error": null | "message", "objects": [...]}]}

Each object has the 2D keys of view 1 plus ``view2_id``, ``reason`` (null
when the 3D result is to be trusted), and for a fiber ``centerline_um``,
``uncertainty_um``, ``method``, ``correspondences``; in dry-fiber mode also
``grasp``, ``alignment_deg`` and ``grasp_points_um`` ({"N": [x, y, z],
"S": ...}: in each gripper's own frame after the turn when the calibrations
of the grippers are given, else in the matrices' frame); for a bond
``fibers`` (two of those curves), ``bond_point_um`` and ``upper_fiber``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fibrobot_core.analysis.pair import analyze_pair
from fibrobot_core.automation.run_folder import recorded_zoom
from fibrobot_core.calibration.identity import MANIPULATORS, cameras_disagree
from fibrobot_core.calibration.store import CalibrationStore, check_calibration, load_calibration
from fibrobot_core.cli.common import fail, write_results
from fibrobot_core.cli.params import params_from_args
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.files import json_text, read_json
from fibrobot_core.vision.frames import as_grey_frame, read_image
from fibrobot_core.zoom import same_zoom


def images_zoom(paths) -> float | None:
    """The zoom the images record (run-folder frames carry it); refused when they disagree."""
    recorded = {p: z for p in paths if (z := recorded_zoom(p)) is not None}
    zooms = sorted(set(recorded.values()))
    if any(not same_zoom(z, zooms[0]) for z in zooms):
        raise BadInputError("the images were taken at different zooms (" + ", ".join(
            f"{Path(p).name}: {z:g}X" for p, z in recorded.items()) + "): analyse each zoom's pairs apart")
    return zooms[0] if zooms else None


def chosen_zoom(args) -> float | None:
    """--zoom, else the zoom the images record, else the one zoom the calibration store holds
    (refused, naming them, when it holds several): never a guess between zooms."""
    if args.zoom is not None:
        return args.zoom
    recorded = images_zoom(args.images)
    if recorded is not None or args.camera_matrices or not Path(args.calibration).is_dir():
        return recorded
    return CalibrationStore(args.calibration).only_zoom()


def check_images_zoom(paths, zoom: float | None) -> None:
    """Every image that records its zoom was taken at the calibrations' ``zoom``."""
    if zoom is None:
        return
    for p in paths:
        z = recorded_zoom(p)
        if z is not None and not same_zoom(z, zoom):
            raise BadInputError(f"{p} was taken at {z:g}X but the calibrations are for {zoom:g}X: give "
                                f"calibrations made at {z:g}X (--zoom {z:g})")


def load_matrices(args) -> tuple[list[np.ndarray], dict, str]:
    """(the two matrices, calibrations by manipulator, frame name); ``args.zoom`` is the zoom chosen."""
    if args.camera_matrices:
        data = read_json(args.camera_matrices, "camera matrices")
        try:
            Ps = [np.asarray(data[k], dtype=np.float64) for k in ("P1", "P2")]
        except (KeyError, TypeError, ValueError) as exc:
            raise BadInputError(f"{args.camera_matrices}: expected {{\"P1\": 3x4, \"P2\": 3x4}} ({exc})") from exc
        if any(P.shape != (3, 4) or not np.isfinite(P).all() for P in Ps):
            raise BadInputError(f"{args.camera_matrices}: P1 and P2 must be finite 3 x 4 matrices")
        return Ps, {}, "camera-matrices"
    path = Path(args.calibration)
    if path.is_dir():
        store = CalibrationStore(path)
        cals = {}
        for name in MANIPULATORS:  # a damaged file is refused, naming it: never another frame instead
            cal = store.latest(name, zoom=args.zoom, refuse_damaged=True)
            if cal is not None:
                cals[name] = cal
        if not cals:
            raise BadInputError(f"no calibration in {path}" + (f" at {args.zoom:g}X" if args.zoom else ""))
    else:
        cal = load_calibration(path)
        cals = {cal.manipulator: cal}
    frame = args.frame or ("N" if "N" in cals else sorted(cals)[0])
    if frame not in cals:
        raise BadInputError(f"no calibration of manipulator {frame} (have {', '.join(sorted(cals))})")
    for cal in cals.values():  # another zoom or exchanged cameras make the matrices wrong; age is rig-check's
        problems = check_calibration(cal, zoom=args.zoom, profile_name=None, max_age_days=float("inf"))
        if problems:
            raise BadInputError("; ".join(problems))
    disagree = cameras_disagree(cals)
    if disagree:
        raise BadInputError(disagree)
    if len(cals[frame].matrices) != 2:
        raise BadInputError(f"the calibration of {frame} has {len(cals[frame].matrices)} cameras; stereo needs 2")
    return cals[frame].matrices, cals, frame


def run_stereo_analyze(args) -> int:
    if len(args.images) % 2:
        return fail("stereo analysis takes images in pairs (view 1, view 2, view 1, view 2, ...); "
                    f"got {len(args.images)}")
    try:
        args.zoom = chosen_zoom(args)
        params = params_from_args(args)
        matrices, cals, frame = load_matrices(args)
        zooms = {c.zoom for c in cals.values() if c.zoom is not None}
        check_images_zoom(args.images, args.zoom if args.zoom is not None else next(iter(zooms), None))
    except FibrobotError as exc:
        return fail(exc)
    pairs, status = [], 0
    for k in range(0, len(args.images), 2):
        names = args.images[k:k + 2]
        entry = {"images": names, "error": None, "objects": []}
        try:
            frames = [as_grey_frame(read_image(n), name=n)[0] for n in names]
            entry.update(analyze_pair(frames, matrices, mode=args.mode, params=params, calibrations=cals, frame=frame,
                                      distortions=cals[frame].distortions if frame in cals else None))
        except FibrobotError as exc:
            entry["error"] = str(exc)
            status = fail(f"{names[0]} + {names[1]}: {exc}")
        pairs.append(entry)
    text = json_text({"schema_version": 1, "frame": frame, "pairs": pairs}, indent=1)
    return write_results(text, args.json, status)
