"""The ``fibrobot`` command.

Subcommands:
  analyze   2D analysis of image files -> JSON and overlay PNGs
  params    print every parameter with its default, unit and range (TOML)

Exit status: 0 when every image was analysed, 2 when any input was bad (the
good ones are still analysed and written).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fibrobot_core import __version__
from fibrobot_core.errors import FibrobotError

EXIT_BAD_INPUT = 2


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fibrobot", description="Fibrobot operator software")
    parser.add_argument("--version", action="version", version=f"fibrobot {__version__}")
    sub = parser.add_subparsers(dest="command")
    an = sub.add_parser("analyze", help="2D analysis of fiber images: JSON and overlays")
    an.add_argument("images", nargs="+", metavar="IMAGE", help="TIFF, PNG, JPEG or BMP files")
    an.add_argument("--um-per-px", type=_positive_float, required=True, help="pixel size in µm")
    an.add_argument("--params", metavar="P.toml", help="parameter file (`fibrobot params` prints a template)")
    an.add_argument("--json", metavar="OUT", help="write the results here (default: standard output)")
    an.add_argument("--overlay-dir", metavar="DIR", help="write one overlay PNG per image here")
    sub.add_parser("params", help="print all parameters with defaults, units and ranges as TOML")
    return parser


def _print_params() -> int:
    from fibrobot_core.params import commented_toml
    from fibrobot_core.vision.params import VisionParams

    sys.stdout.write(commented_toml(VisionParams()))
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from fibrobot_core.params import load_params
    from fibrobot_core.vision.frames import as_grey_frame, read_image
    from fibrobot_core.vision.overlay import write_overlay
    from fibrobot_core.vision.params import VisionParams
    from fibrobot_core.vision.pipeline import SCHEMA_VERSION, analyze_image

    params = VisionParams()
    if args.params:
        try:
            params = load_params(VisionParams, args.params)
        except FibrobotError as exc:
            print(f"fibrobot: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    overlay_dir = Path(args.overlay_dir) if args.overlay_dir else None
    if overlay_dir is not None:
        try:
            overlay_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            print(f"fibrobot: error: cannot create overlay folder {overlay_dir}: {exc.strerror}", file=sys.stderr)
            return EXIT_BAD_INPUT

    entries = []
    status = 0
    for name in args.images:
        entry = {"path": name, "um_per_px": args.um_per_px, "error": None, "warnings": [], "objects": []}
        try:
            raw = read_image(name)
            frame, warnings = as_grey_frame(raw, name=name)
            result = analyze_image(frame, um_per_px=args.um_per_px, params=params)
            result.path = name
            result.warnings = warnings + result.warnings
            entry = result.to_dict()
            for w in result.warnings:
                print(f"fibrobot: warning: {w}", file=sys.stderr)
            if overlay_dir is not None:
                write_overlay(overlay_dir / (Path(name).stem + "_overlay.png"), frame, result)
        except FibrobotError as exc:
            entry["error"] = str(exc)
            print(f"fibrobot: error: {exc}", file=sys.stderr)
            status = EXIT_BAD_INPUT
        except OSError as exc:
            entry["error"] = f"{name}: {exc}"
            print(f"fibrobot: error: {name}: {exc}", file=sys.stderr)
            status = EXIT_BAD_INPUT
        entries.append(entry)

    document = {"schema_version": SCHEMA_VERSION, "images": entries}
    text = json.dumps(document, indent=1, ensure_ascii=False)
    if args.json:
        try:
            out = Path(args.json)
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = out.with_suffix(out.suffix + ".tmp")
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(out)  # never leave a half-written file behind
        except OSError as exc:
            print(f"fibrobot: error: cannot write {args.json}: {exc.strerror or exc}", file=sys.stderr)
            sys.stdout.write(text + "\n")  # do not lose the results
            return EXIT_BAD_INPUT
    else:
        sys.stdout.write(text + "\n")
    return status


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "analyze":
        return _analyze(args)
    if args.command == "params":
        return _print_params()
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
