"""``fibrobot params``: every parameter set (vision, the grasp rules of each mode, the 3D
reconstruction, the motion) with its defaults, units and ranges as commented TOML; the
presets; and :func:`params_from_args`, the ``--params FILE`` / ``--preset NAME`` of every
command that uses the parameters."""

from __future__ import annotations

import sys
from pathlib import Path

from fibrobot_core.automation.presets import is_builtin, load_run_params, preset_files, preset_summary
from fibrobot_core.automation.run_params import RunParams, params_hash
from fibrobot_core.cli.common import check_output_file, fail
from fibrobot_core.errors import FibrobotError
from fibrobot_core.files import write_text_atomically
from fibrobot_core.params import commented_toml
from fibrobot_core.station.data_dir import DataDir


def params_from_args(args) -> RunParams:
    """The tree ``--preset`` and ``--params`` choose (the defaults without either); a bad one raises
    a :class:`~fibrobot_core.errors.ParameterError` naming the file and the field."""
    lab = DataDir.chosen(getattr(args, "data_dir", None)).presets
    return load_run_params(getattr(args, "params", None), getattr(args, "preset", None), lab)


def run_params(args) -> int:
    lab = DataDir.chosen(args.data_dir).presets
    if args.presets:
        for name, path in preset_files(lab).items():
            where = "shipped" if is_builtin(path) else str(path)
            print(f"{name}\t{preset_summary(path)} ({where})")
        return 0
    if problem := check_output_file(args.out, "--out"):
        return fail(problem)
    try:
        tree = params_from_args(args)
    except FibrobotError as exc:
        return fail(exc)
    chosen = " + ".join(x for x in (f"preset {args.preset}" if args.preset else "",
                                    f"file {args.params}" if args.params else "") if x) or "the defaults"
    text = (f"# Fibrobot's parameters: {chosen} (hash {params_hash(tree)})\n"
            "# Each table is one typed set; every field's meaning, [unit] and allowed range precede it.\n"
            "# Pass a file like this with --params FILE; fields and tables left out keep their defaults.\n\n"
            + commented_toml(tree))
    if args.out:
        try:
            write_text_atomically(Path(args.out), text)
        except OSError as exc:
            return fail(f"cannot write {args.out}: {exc.strerror or exc}")
        print(f"wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0
