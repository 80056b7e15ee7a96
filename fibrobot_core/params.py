"""Typed parameter sets with units, documented defaults, ranges and TOML I/O.

A parameter set is a frozen dataclass whose fields are declared with
:func:`param`.  Each field carries its unit, its allowed range (or choices) and
a one-line description; :func:`validate` checks an instance, and
:func:`params_from_mapping` builds one from a TOML table with messages that name
the bad field and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any, TypeVar

import tomli_w

from fibrobot_core.errors import ParameterError
from fibrobot_core.files import write_text_atomically

T = TypeVar("T")


def param(
    default: Any,
    *,
    unit: str,
    doc: str,
    min: float | None = None,  # noqa: A002 - reads naturally at the call site
    max: float | None = None,  # noqa: A002
    choices: tuple[str, ...] | None = None,
) -> Any:
    """Declare a parameter field: default, unit ("" for none), range, meaning."""
    return dataclasses.field(
        default=default,
        metadata={"unit": unit, "doc": doc, "min": min, "max": max, "choices": choices},
    )


def describe(params_type: type) -> list[dict[str, Any]]:
    """One row per field: name, default, unit, range, doc (for docs and the GUI)."""
    rows = []
    for f in dataclasses.fields(params_type):
        rows.append({"name": f.name, "default": f.default, **f.metadata})
    return rows


def _check_field(section: str, f: dataclasses.Field, value: Any) -> Any:
    where = f"{section}.{f.name}" if section else f.name
    meta = f.metadata
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    expected = type(f.default)
    if expected is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"{where} = {value!r}: expected true or false")
        return value
    if expected is str:
        if not isinstance(value, str):
            raise ParameterError(f"{where} = {value!r}: expected a string")
        if meta.get("choices") and value not in meta["choices"]:
            allowed = ", ".join(repr(c) for c in meta["choices"])
            raise ParameterError(f"{where} = {value!r}: allowed values are {allowed}")
        return value
    if expected in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{where} = {value!r}: expected a number{unit}")
        try:
            if expected is int:
                if isinstance(value, float) and not value.is_integer():
                    raise ParameterError(f"{where} = {value!r}: expected a whole number{unit}")
                value = int(value)
            else:
                value = float(value)
        except OverflowError:
            raise ParameterError(f"{where}: the number is far too large{unit}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise ParameterError(f"{where} = {value!r}: expected a finite number{unit}")
        lo, hi = meta.get("min"), meta.get("max")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            lo_s = "-inf" if lo is None else f"{lo:g}"
            hi_s = "inf" if hi is None else f"{hi:g}"
            shown = f"{value:g}" if abs(value) < 1e300 else "a huge number"
            raise ParameterError(f"{where} = {shown} is out of range: allowed {lo_s} .. {hi_s}{unit}")
        return value
    return value


def validate(params: Any) -> None:
    """Raise :class:`ParameterError` naming the first field that is out of range."""
    params_from_mapping(type(params), params_to_mapping(params))


def params_from_mapping(params_type: type[T], data: dict[str, Any], section: str = "") -> T:
    """Build and validate a parameter set from a (TOML) mapping.

    Missing fields take their defaults; unknown fields are an error (a typo
    must not silently fall back to a default).
    """
    if not isinstance(data, dict):
        raise ParameterError(f"[{section}] must be a table of parameters, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(params_type)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        where = f"[{section}]" if section else "the parameter file"
        raise ParameterError(
            f"unknown parameter {unknown[0]!r} in {where}; known: {', '.join(sorted(fields))}"
        )
    values = {}
    for name, value in data.items():
        f = fields[name]
        sub = f"{section}.{name}" if section else name
        if f.default_factory is not dataclasses.MISSING and dataclasses.is_dataclass(f.default_factory()):
            values[name] = params_from_mapping(type(f.default_factory()), value, sub)
        else:
            values[name] = _check_field(section, f, value)
    result = params_type(**values)
    _cross_check = getattr(result, "check", None)
    if callable(_cross_check):
        _cross_check()
    return result


def params_to_mapping(params: Any) -> dict[str, Any]:
    """The inverse of :func:`params_from_mapping` (nested dataclasses become tables)."""
    return dataclasses.asdict(params)


def read_toml(path: str | Path) -> dict[str, Any]:
    """The tables of a parameter file as they are written (nothing filled in), with errors naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise ParameterError(f"parameter file {path} is not UTF-8 text (byte {exc.start}); save it as UTF-8") from exc
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"parameter file {path} is not valid TOML: {exc}") from exc


def merged(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over``'s tables and fields in place of ``base``'s, the rest of ``base`` kept (tables merged field by
    field): a parameter file over a preset."""
    out = dict(base)
    for key, value in over.items():
        out[key] = merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def load_params(params_type: type[T], path: str | Path) -> T:
    """Read a parameter set from a TOML file, with errors naming file and field."""
    path = Path(path)
    data = read_toml(path)
    try:
        return params_from_mapping(params_type, data)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from exc


def save_params(params: Any, path: str | Path) -> None:
    """Write a parameter set as TOML (all fields, so the file documents itself)."""
    write_text_atomically(path, tomli_w.dumps(params_to_mapping(params)))


def table_summary(params_type: type) -> str:
    """The first paragraph of a parameter set's docstring on one line ("" without one of its own)."""
    doc = (params_type.__doc__ or "").strip()
    if doc.startswith(f"{params_type.__name__}("):  # (the dataclass's generated signature)
        return ""
    return " ".join(doc.split("\n\n")[0].split())


def commented_toml(params: Any) -> str:
    """TOML of a nested parameter set with each field's meaning, unit and range
    as a comment: a template an operator can edit."""
    lines: list[str] = []
    for f in dataclasses.fields(params):
        section = getattr(params, f.name)
        if not dataclasses.is_dataclass(section):
            continue
        summary = table_summary(type(section))
        if summary:
            lines.append(f"# {summary}")
        lines.append(f"[{f.name}]")
        for row in describe(type(section)):
            value = getattr(section, row["name"])
            if row.get("choices"):
                allowed = "one of " + ", ".join(repr(c) for c in row["choices"])
            elif row.get("min") is not None or row.get("max") is not None:
                lo = "-inf" if row.get("min") is None else f"{row['min']:g}"
                hi = "inf" if row.get("max") is None else f"{row['max']:g}"
                allowed = f"{lo} .. {hi}"
            else:
                allowed = ""
            unit = f" [{row['unit']}]" if row["unit"] else ""
            lines.append(f"# {row['doc']}{unit}" + (f"; {allowed}" if allowed else ""))
            lines.append(tomli_w.dumps({row["name"]: value}).strip())
        lines.append("")
    return "\n".join(lines)
