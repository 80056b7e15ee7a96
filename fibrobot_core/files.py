"""Writing result and record files so that a crash or a full disk never
leaves half a file where a good one was, and reading the files that come
from elsewhere within bounds.

Every result file (overlays, scenes, frames, presets, parameter files, CSV
exports, JSON reports, screenshots, calibrations) goes through
:func:`write_bytes_atomically`.  Paths are handled as the OS has them:
a file or folder name that is not UTF-8 (``b"caf\\xe9"``) arrives in Python
as a str with surrogate escapes (:func:`os.fsdecode`), is written through
Python's own file API (which gives the OS its bytes back), and is escaped
in JSON by :func:`json_text`, never an ``UnicodeEncodeError``.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path

from fibrobot_core.errors import BadInputError

#: a JSON document read from elsewhere larger than this is refused before parsing
MAX_JSON_BYTES = 64 * 1024 * 1024

#: the names the program gives files from a name it knows (a manipulator, a camera, a step)
_FILE_PART = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,31}")
_SURROGATE = re.compile("[\ud800-\udfff]")


def write_bytes_atomically(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path``, fsync it, then rename
    it over ``path``: a reader sees the old file or the new one, never part.

    Raises :class:`IsADirectoryError` when ``path`` is a folder (or names none),
    :class:`OSError` when the folder cannot be made or written."""
    path = Path(path)
    if path.name in ("", ".", "..") or path.is_dir():
        raise IsADirectoryError(21, "is a folder; give a file name", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".fibrobot-", suffix=".tmp")
    try:
        os.chmod(tmp, _mode_for(path))  # mkstemp makes it private; a result file is as readable as any other
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text_atomically(path: str | Path, text: str) -> Path:
    """:func:`write_bytes_atomically` of ``text`` as UTF-8 (surrogate escapes,
    from names that are not UTF-8, written as the bytes they stand for)."""
    return write_bytes_atomically(path, text.encode("utf-8", "surrogateescape"))


def json_text(document: object, **dumps_options) -> str:
    """``json.dumps`` that never fails on a path that is not UTF-8: non-ASCII text
    stays readable (``ensure_ascii=False``), and the surrogate escapes standing for
    the undecodable bytes become ``\\udcXX`` escapes (valid JSON, ASCII, and
    ``os.fsencode(json.loads(...))`` gives the original bytes back)."""
    dumps_options.setdefault("ensure_ascii", False)
    text = json.dumps(document, **dumps_options)
    return _SURROGATE.sub(lambda m: f"\\u{ord(m.group()):04x}", text)


def unused_path(folder: Path, stem: str, suffix: str = ".json") -> Path:
    """``folder/stem+suffix``, or ``stem_2``, ``stem_3``... if taken: a history's files are never overwritten."""
    path = folder / f"{stem}{suffix}"
    n = 2
    while path.exists():
        path = folder / f"{stem}_{n}{suffix}"
        n += 1
    return path


def safe_file_part(name: object, what: str) -> str:
    """``name`` when it can name a file inside a folder of ours (letters, digits,
    ``_`` and ``-``; 32 at most), else :class:`BadInputError`: a name from an
    input file (a calibration's manipulator) never picks where a file goes."""
    if not isinstance(name, str) or not _FILE_PART.fullmatch(name):
        raise BadInputError(f"{what} {name!r} cannot name a file: letters, digits, '_' and '-' only "
                            "(at most 32, not starting with '_' or '-')")
    return name


def _mode_for(path: Path) -> int:
    try:
        return path.stat().st_mode & 0o777
    except OSError:
        return new_file_mode()


def new_file_mode() -> int:
    """The permissions a new file gets (``0o666`` less the umask): temporary files are
    made private, and get these before they take a result file's place."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def read_limited(path: str | Path, what: str, max_bytes: int) -> bytes:
    """The bytes of ``path``, refused (:class:`BadInputError`, naming ``what``, the
    size and the limit) when larger than ``max_bytes``: checked before reading, and
    the read never takes more, should the file grow meanwhile."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            data = fh.read(max_bytes + 1) if size <= max_bytes else b""
    except IsADirectoryError as exc:
        raise BadInputError(f"cannot read {what} {path}: it is a folder; give a file") from exc
    except OSError as exc:
        raise BadInputError(f"cannot read {what} {path}: {exc.strerror or exc}") from exc
    if size > max_bytes or len(data) > max_bytes:
        raise BadInputError(f"{what} {path} is {_size(max(size, len(data)))}; the limit is {_size(max_bytes)}: "
                            "is it the right file?")
    return data


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.0f} kB"


def read_json(path: str | Path, what: str, *, corrupt_hint: str = "", max_bytes: int = MAX_JSON_BYTES) -> object:
    """The JSON document at ``path``, or :class:`BadInputError` naming
    ``what`` it should be and why it could not be read (too large, not
    JSON, nested too deep)."""
    path = Path(path)
    data = read_limited(path, what, max_bytes)
    try:
        return json.loads(data.decode("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BadInputError(f"{what} {path} is corrupt (not valid JSON: {exc}){corrupt_hint}") from exc
    except RecursionError as exc:
        raise BadInputError(f"{what} {path} is corrupt (nested too deep to be one){corrupt_hint}") from exc
