"""Writing result and record files so that a crash or a full disk never
leaves half a file where a good one was."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from fibrobot_core.errors import BadInputError


def write_text_atomically(path: str | Path, text: str) -> Path:
    """Write ``text`` to a temporary file beside ``path``, then rename it
    over ``path``: a reader sees the old file or the new one, never part."""
    path = Path(path)
    if path.is_dir() or path.name in ("", ".", ".."):
        raise IsADirectoryError(21, "is a folder; give a file name", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, _mode_for(path))  # mkstemp makes it private; a result file is as readable as any other
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _mode_for(path: Path) -> int:
    try:
        return path.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def read_json(path: str | Path, what: str, *, corrupt_hint: str = "") -> object:
    """The JSON document at ``path``, or :class:`BadInputError` naming
    ``what`` it should be and why it could not be read."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BadInputError(f"cannot read {what} {path}: {exc.strerror or exc}") from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BadInputError(f"{what} {path} is corrupt (not valid JSON: {exc}){corrupt_hint}") from exc
