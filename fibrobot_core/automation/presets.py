"""Presets: named parameter files, one per fiber type and gripper.

A preset is a TOML file of the parameter tree (:class:`RunParams`); the
tables and fields it leaves out keep their defaults, so a preset holds what
its kind of sample changes.  The shipped ones live beside this module
(``presets/*.toml``); a lab adds its own as ``<data folder>/presets/NAME.toml``
(one of the same name is used in place of the shipped one).  ``--preset NAME``
chooses one; ``--params FILE`` is laid over it (its fields win), or over the
defaults when no preset is chosen."""

from __future__ import annotations

import re
from pathlib import Path

from fibrobot_core.automation.run_params import RunParams
from fibrobot_core.errors import ParameterError
from fibrobot_core.params import merged, params_from_mapping, params_to_mapping, read_toml, save_params

BUILTIN_DIR = Path(__file__).with_name("presets")
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


def preset_files(lab_dir: str | Path | None = None) -> dict[str, Path]:
    """Every preset by name: the shipped ones, then the lab's (``lab_dir``), which win on a shared name."""
    found: dict[str, Path] = {}
    for folder in (BUILTIN_DIR, None if lab_dir is None else Path(lab_dir)):
        if folder is not None and folder.is_dir():
            found.update({p.stem: p for p in sorted(folder.glob("*.toml"))})
    return dict(sorted(found.items()))


def is_builtin(path: Path) -> bool:
    return Path(path).parent == BUILTIN_DIR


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


def _mapping(path: Path, what: str) -> dict:
    data = read_toml(path)
    try:
        params_from_mapping(RunParams, data)  # checked alone first: the message names the file it is in
    except ParameterError as exc:
        raise ParameterError(f"{what} {path}: {exc}") from exc
    return data


def preset_path(name: str, lab_dir: str | Path | None = None) -> Path:
    """The file of the preset ``name``; an unknown name is a :class:`ParameterError` listing the known ones."""
    known = preset_files(lab_dir)
    if name not in known:
        raise ParameterError(f"no preset named {name!r}; the presets are: {', '.join(known) or '(none)'} "
                             "(fibrobot params --presets lists them)")
    return known[name]


def load_run_params(params: str | Path | None = None, preset: str | None = None,
                    lab_dir: str | Path | None = None) -> RunParams:
    """The tree of the preset ``preset`` (a name) with the parameter file ``params`` laid over it; either
    may be None (no preset: the defaults; no file: the preset as it is).  A bad file or preset is a
    :class:`ParameterError` naming it and the field."""
    data: dict = {}
    if preset:
        data = _mapping(preset_path(preset, lab_dir), f"preset {preset!r}:")
    if params:
        data = merged(data, _mapping(Path(params).expanduser(), "parameter file"))
    try:
        return params_from_mapping(RunParams, data)
    except ParameterError as exc:  # (each alone was good: a cross-field check of the two together)
        raise ParameterError(f"preset {preset!r} with {params}: {exc}") from exc


def save_preset(params: RunParams, name: str, lab_dir: str | Path) -> Path:
    """``params`` saved as the lab's preset ``name`` (``lab_dir/NAME.toml``, every field); its path."""
    if not NAME.fullmatch(name or ""):
        raise ParameterError(f"preset name {name!r}: letters, digits, '.', '-' and '_' only (up to 64)")
    path = Path(lab_dir) / f"{name}.toml"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        save_params(params, path)
    except OSError as exc:
        raise ParameterError(f"cannot save preset {name!r} to {path}: {exc.strerror or exc}") from exc
    return path


def differences(params: RunParams, base: RunParams | None = None) -> dict:
    """The tables and fields of ``params`` that differ from ``base`` (default: the defaults)."""
    a, b = params_to_mapping(params), params_to_mapping(base or RunParams())
    return {t: {k: v for k, v in fields.items() if b[t][k] != v} for t, fields in a.items()
            if any(b[t][k] != v for k, v in fields.items())}
