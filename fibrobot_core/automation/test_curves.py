"""A force test's curve in the run folder: one HDF5 file per test (h5py), CSV on export.

HDF5 because a test is a few thousand samples of several channels with units and metadata, read
back by any analysis tool (h5py, MATLAB, HDFView) without a parser of ours; each dataset carries its
``unit`` attribute, the file its test's kind, parameters, result and sample metadata as JSON
attributes.  Written to a temporary file beside the target, then moved into place: a test's file
exists whole or not at all.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import write_text_atomically

FORMAT = "fibrobot force test"
FORMAT_VERSION = 1

UNITS = {"t_s": "s", "force_uN": "µN", "displacement_um": "µm", "skew_s": "s"}


def unit_of(name: str) -> str:
    if name in UNITS:
        return UNITS[name]
    for suffix, unit in (("_um", "µm"), ("_uN", "µN"), ("_s", "s")):
        if name.endswith(suffix):
            return unit
    return ""


def write_curve(path: str | Path, curve: dict[str, np.ndarray], *, attrs: dict) -> Path:
    """``curve``'s columns as datasets (each with its unit) and ``attrs`` (JSON-able) as the file's attributes."""
    import h5py

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".test-", suffix=".h5")
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            for key, value in attrs.items():
                f.attrs[key] = json.dumps(value)
            for name, values in curve.items():
                ds = f.create_dataset(name, data=np.asarray(values, dtype=np.float64), compression="gzip")
                ds.attrs["unit"] = unit_of(name)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_curve(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """(columns, attributes) of a test's file; a file that is not one is refused in one line."""
    import h5py

    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise BadInputError(f"{path} is not a Fibrobot force test (HDF5 without its format attribute)")
            columns = {name: np.asarray(f[name]) for name in f.keys()}
            attrs = {k: (json.loads(v) if isinstance(v, str) and k not in ("format",) else v)
                     for k, v in f.attrs.items()}
    except (OSError, ValueError) as exc:
        raise BadInputError(f"{path} cannot be read as a force test ({exc}): give a tests/*.h5 file of a run "
                            "folder") from exc
    return columns, attrs


def curve_csv(columns: dict[str, np.ndarray]) -> str:
    """The columns as CSV, each header with its unit (``force_uN [µN]``)."""
    names = list(columns)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow([f"{n} [{unit_of(n)}]" if unit_of(n) else n for n in names])
    for row in zip(*(columns[n] for n in names)):
        w.writerow([f"{v:.9g}" for v in row])
    return buf.getvalue()


def export_curve_csv(h5_path: str | Path, csv_path: str | Path) -> int:
    columns, _attrs = read_curve(h5_path)
    write_text_atomically(Path(csv_path), curve_csv(columns))
    return len(next(iter(columns.values()), ()))
