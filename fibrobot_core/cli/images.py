"""``fibrobot analyze`` (2D; stereo pairs go to :mod:`.stereo`), ``fibrobot
evaluate`` and ``fibrobot params``.

analyze exits 0 when every image was analysed, 2 when any input was bad
(the good ones are still analysed and written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fibrobot_core.analysis.image import SCHEMA_VERSION, analyze_image
from fibrobot_core.analysis.overlay import write_overlay
from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.cli.common import (
    EXIT_BAD_INPUT,
    check_output_file,
    fail,
    one_line_error,
    print_error,
    print_warning,
)
from fibrobot_core.cli.stereo import run_stereo_analyze
from fibrobot_core.errors import FibrobotError
from fibrobot_core.files import json_text, write_text_atomically
from fibrobot_core.grasp.evaluation import Agreement, compare_with_operator, read_operator_csv
from fibrobot_core.params import commented_toml, load_params
from fibrobot_core.vision.bit_depth import file_significant_bits
from fibrobot_core.vision.frames import as_grey_frame, read_image


def run_params(args: argparse.Namespace) -> int:
    sys.stdout.write(commented_toml(VisionParams()))
    return 0


def load_vision_params(path: str | None) -> VisionParams:
    return load_params(VisionParams, path) if path else VisionParams()


def run_evaluate(args: argparse.Namespace) -> int:
    if problem := check_output_file(args.json, "--json"):
        return fail(problem)
    try:
        params = load_vision_params(args.params)
        truth = read_operator_csv(args.truth)
    except FibrobotError as exc:
        return fail(exc)
    names = {Path(n).name for n in args.images}
    for unknown in sorted(set(truth) - names):
        print_warning(f"{args.truth} lists {unknown!r}, which is not among the images")
    total = Agreement()
    per_image = []
    status = 0
    n_choices = 0
    for name in args.images:
        try:
            frame, _ = as_grey_frame(read_image(name), name=name)
            result = analyze_image(frame, um_per_px=args.um_per_px, params=params, mode="wet", name=name,
                                   significant_bits=file_significant_bits(name))
        except Exception as exc:  # noqa: BLE001 - one bad image must not end the evaluation
            message = one_line_error(name, exc)
            status = fail(message)
            per_image.append({"path": name, "error": message})
            continue
        n_choices += len(truth.get(Path(name).name, []))
        agreement = compare_with_operator(result.objects, truth.get(Path(name).name, []),
                                          um_per_px=args.um_per_px, tolerance_um=args.tolerance_um)
        total.add(agreement)
        per_image.append({"path": name, "error": None, **agreement.to_dict()})
    summary = total.to_dict()

    def fmt(x, spec=".3f"):
        return "n/a" if x is None else format(x, spec)

    print(f"images {len(args.images)} ({sum(e['error'] is None for e in per_image)} analysed), "
          f"operator choices on them {n_choices}, tolerance {args.tolerance_um:g} µm")
    print(f"TP {total.tp}  FN {total.fn}  FP {total.fp}  TN {total.tn}")
    print(f"sensitivity {fmt(total.sensitivity)}  specificity {fmt(total.specificity)}  "
          f"mean grasp-point distance {fmt(total.mean_distance_um, '.1f')} µm")
    if args.json:
        document = {"schema_version": 1, "tolerance_um": args.tolerance_um, "total": summary, "images": per_image}
        try:
            write_text_atomically(Path(args.json), json_text(document, indent=1))
        except OSError as exc:
            return fail(f"cannot write {args.json}: {exc.strerror or exc}")
    return status


def run_analyze(args: argparse.Namespace) -> int:
    if args.calibration or args.camera_matrices:
        if args.mode == "wet":
            return fail("--calibration / --camera-matrices are for the stereo modes: add --mode dry-fiber "
                        "or --mode bond")
        if args.calibration and args.camera_matrices:
            return fail("give --calibration or --camera-matrices, not both")
        return run_stereo_analyze(args)
    if args.um_per_px is None:
        return fail("--um-per-px is required (or --calibration / --camera-matrices for stereo pairs)")
    try:
        params = load_vision_params(args.params)
    except FibrobotError as exc:
        return fail(exc)
    overlay_dir = Path(args.overlay_dir) if args.overlay_dir else None
    if overlay_dir is not None:
        try:
            overlay_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            return fail(f"cannot create overlay folder {overlay_dir}: {exc.strerror}")

    entries = []
    status = 0
    overlay_names: set[str] = set()
    for name in args.images:
        entry = {"path": name, "um_per_px": args.um_per_px, "mode": args.mode, "error": None, "warnings": [],
                 "objects": []}
        try:
            raw = read_image(name)
            frame, warnings = as_grey_frame(raw, name=name)
            result = analyze_image(frame, um_per_px=args.um_per_px, params=params, mode=args.mode, name=name,
                                   significant_bits=file_significant_bits(name))
            result.path = name
            result.warnings = warnings + result.warnings
            entry = result.to_dict()
            for w in result.warnings:
                print_warning(w)
            if overlay_dir is not None:
                overlay = overlay_dir / _unique_overlay_name(Path(name), overlay_names)
                write_overlay(overlay, frame, result)
                entry["overlay"] = str(overlay)
        except Exception as exc:  # noqa: BLE001 - one bad image must not end the batch
            entry["error"] = one_line_error(name, exc)
            status = fail(entry["error"])
        entries.append(entry)

    document = {"schema_version": SCHEMA_VERSION, "images": entries}
    text = json_text(document, indent=1, allow_nan=False)
    if args.json:
        try:
            write_text_atomically(Path(args.json), text)
        except OSError as exc:
            print_error(f"cannot write {args.json}: {exc.strerror or exc}; the results follow on standard output")
            sys.stdout.write(text + "\n")  # do not lose the results
            return EXIT_BAD_INPUT
    else:
        sys.stdout.write(text + "\n")
    return status


def _unique_overlay_name(image: Path, used: set[str]) -> str:
    """``<stem>_overlay.png``, numbered when two images share a stem."""
    name = f"{image.stem}_overlay.png"
    n = 2
    while name in used:
        name = f"{image.stem}_{n}_overlay.png"
        n += 1
    used.add(name)
    return name
