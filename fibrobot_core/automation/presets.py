"""Presets: named parameter files, one per fiber type and gripper.

A preset is a TOML file of the parameter tree (:class:`RunParams`); the
tables and fields it leaves out keep their defaults, so a preset holds what
its kind of sample changes.  The shipped ones live beside this module
(``presets/*.toml``); a lab adds its own as ``<data folder>/presets/NAME.toml``
(one of the same name is used in place of the shipped one).  ``--params``
takes a file or a preset's name."""

from __future__ import annotations

from pathlib import Path

from fibrobot_core.automation.run_params import RunParams
from fibrobot_core.errors import ParameterError
from fibrobot_core.params import load_params

BUILTIN_DIR = Path(__file__).with_name("presets")


def preset_files(lab_dir: str | Path | None = None) -> dict[str, Path]:
    """Every preset by name: the shipped ones, then the lab's (``lab_dir``), which win on a shared name."""
    found: dict[str, Path] = {}
    for folder in (BUILTIN_DIR, None if lab_dir is None else Path(lab_dir)):
        if folder is not None and folder.is_dir():
            found.update({p.stem: p for p in sorted(folder.glob("*.toml"))})
    return dict(sorted(found.items()))


def preset_summary(path: Path) -> str:
    """The first comment line of a preset file (what it is for), or ""."""
    try:
        for line in path.read_text(encoding="utf-8-sig").splitlines():
            if line.startswith("#"):
                return line.lstrip("# ").strip()
            if line.strip():
                break
    except (OSError, UnicodeDecodeError):
        pass
    return ""


def load_run_params(spec: str | Path | None, lab_dir: str | Path | None = None) -> RunParams:
    """The tree of ``spec``: None the defaults, a path to a TOML file, or a preset's name.

    An unknown name or a malformed preset is a :class:`ParameterError` naming it
    (and, for a name, the known presets)."""
    if spec is None or spec == "":
        return RunParams()
    text = str(spec)
    path = Path(text).expanduser()
    known = preset_files(lab_dir)
    if text in known and not path.exists():
        try:
            return load_params(RunParams, known[text])
        except ParameterError as exc:
            raise ParameterError(f"preset {text!r} is malformed: {exc}") from exc
    if path.suffix == ".toml" or path.exists() or "/" in text:
        return load_params(RunParams, path)
    raise ParameterError(f"no preset named {text!r} and no such parameter file; the presets are: "
                         + (", ".join(known) or "(none)") + " (fibrobot params --presets lists them)")

