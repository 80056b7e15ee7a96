"""``fibrobot analyze`` (2D; stereo pairs go to :mod:`.stereo`) and ``fibrobot
evaluate`` (``fibrobot params`` is :mod:`.params`'s).

analyze exits 0 when every image was analysed, 2 when any input was bad
(the good ones are still analysed and written).
"""

from __future__ import annotations

import argparse
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from fibrobot_core.analysis.image import SCHEMA_VERSION, analyze_image
from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.cli.batch import ImageJob, Progress, analyse_all, document_text, parse_jobs
from fibrobot_core.cli.common import (
    EXIT_BAD_INPUT,
    check_output_file,
    fail,
    one_line_error,
    print_error,
    print_warning,
    write_results,
)
from fibrobot_core.cli.stereo import run_stereo_analyze
from fibrobot_core.errors import FibrobotError
from fibrobot_core.files import json_text, write_text_atomically
from fibrobot_core.grasp.evaluation import Agreement, BondAgreement, compare_bonds_with_operator, compare_with_operator
from fibrobot_core.grasp.operator_csv import read_operator_file
from fibrobot_core.vision.bit_depth import file_significant_bits
from fibrobot_core.vision.frames import as_grey_frame, read_image


def load_vision_params(args: argparse.Namespace) -> VisionParams:
    """The tree of ``--preset`` / ``--params`` (a RunParams: the analysis reads its VisionParams part)."""
    from fibrobot_core.cli.params import params_from_args

    return params_from_args(args)


def run_evaluate(args: argparse.Namespace) -> int:
    if problem := check_output_file(args.json, "--json"):
        return fail(problem)
    try:
        params = load_vision_params(args)
        choices = read_operator_file(args.truth)
    except FibrobotError as exc:
        return fail(exc)
    truth, bonds = choices.fibers, choices.bonds
    names = {Path(n).name for n in args.images}
    for unknown in sorted(choices.images() - names):
        print_warning(f"{args.truth} lists {unknown!r}, which is not among the images")
    total = Agreement()
    bonds_total = BondAgreement()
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
        entry = {"path": name, "error": None, **agreement.to_dict()}
        if bonds:
            bond_agreement = compare_bonds_with_operator(result.objects, bonds.get(Path(name).name, []),
                                                         um_per_px=args.um_per_px, tolerance_um=args.tolerance_um)
            bonds_total.add(bond_agreement)
            entry["bonds"] = bond_agreement.to_dict()
        per_image.append(entry)
    summary = total.to_dict()
    if bonds:
        summary["bonds"] = bonds_total.to_dict()

    def fmt(x, spec=".3f"):
        return "n/a" if x is None else format(x, spec)

    print(f"images {len(args.images)} ({sum(e['error'] is None for e in per_image)} analysed), "
          f"operator choices on them {n_choices}, tolerance {args.tolerance_um:g} µm")
    print(f"TP {total.tp}  FN {total.fn}  FP {total.fp}  TN {total.tn}")
    print(f"sensitivity {fmt(total.sensitivity)}  specificity {fmt(total.specificity)}  "
          "(per object, tangles included)")
    print(f"grasp points on the {len(total.distances_um)} fibers both chose: mean distance "
          f"{fmt(total.mean_distance_um, '.1f')} µm, median {fmt(total.median_distance_um, '.1f')} µm")
    if bonds:
        others = ", ".join(f"{n} as {c}" for c, n in sorted(bonds_total.other_class.items())) or "none as another class"
        print(f"bonds the operator marked {bonds_total.marked}: found as bonds {bonds_total.found} "
              f"({fmt(bonds_total.found_fraction)}), {others}, on no object {bonds_total.missed}; "
              f"bonds found but not marked {bonds_total.not_marked}")
    repeated = total.repeated_rows + bonds_total.repeated_rows
    if repeated:
        print_warning(f"{args.truth}: {repeated} rows list an object already listed (counted once)")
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
        if args.jobs != "1":
            return fail("--jobs is for the one-view analysis; stereo pairs are analysed one by one: "
                        "leave out --jobs")
        return run_stereo_analyze(args)
    if args.um_per_px is None:
        return fail("--um-per-px is required (or --calibration / --camera-matrices for stereo pairs)")
    n_processes, problem = parse_jobs(args.jobs)
    if problem:
        return fail(problem)
    try:
        params = load_vision_params(args)
    except FibrobotError as exc:
        return fail(exc)
    overlay_dir = Path(args.overlay_dir) if args.overlay_dir else None
    if overlay_dir is not None:
        try:
            overlay_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            return fail(f"cannot create overlay folder {overlay_dir}: {exc.strerror}")

    overlay_names: set[str] = set()  # named in the images' order, whichever process draws them
    jobs = [ImageJob(name, args.um_per_px, args.mode, None if overlay_dir is None
                     else str(overlay_dir / _unique_overlay_name(Path(name), overlay_names)))
            for name in args.images]
    entries = []
    status = 0
    progress = Progress(len(jobs))
    try:
        for outcome in analyse_all(jobs, params, n_processes):
            for kind, message in outcome.messages:
                if kind == "warning":
                    progress.say(print_warning, message)
                else:
                    progress.say(print_error, message)
                    status = EXIT_BAD_INPUT
            entries.append(outcome.text)
            progress.step()
    except BrokenProcessPool as exc:
        progress.finish()
        return fail(f"the worker processes of --jobs {args.jobs} stopped ({exc}); run again without --jobs")
    finally:
        progress.finish()

    text = document_text(SCHEMA_VERSION, entries)
    return write_results(text, args.json, status)


def _unique_overlay_name(image: Path, used: set[str]) -> str:
    """``<stem>_overlay.png``, numbered when two images share a stem."""
    name = f"{image.stem}_overlay.png"
    n = 2
    while name in used:
        name = f"{image.stem}_{n}_overlay.png"
        n += 1
    used.add(name)
    return name
