"""The glass heights measured by touch-down, kept per rig beside its calibrations (``heights.toml``).

One table per manipulator: its position at the contact (its own frame, µm), the contact height that was
expected, and when it was measured.  Written atomically; a broken file is named with what to do.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import tomli_w

from fibrobot_core.automation.touch_down import TouchDown
from fibrobot_core.errors import ParameterError
from fibrobot_core.files import write_text_atomically

FILE_NAME = "heights.toml"
_KEYS = {"contact_um", "expected_contact_z_um", "measured_at"}


class HeightsStore:
    def __init__(self, folder: str | Path):
        self.path = Path(folder) / FILE_NAME

    def load(self) -> dict[str, TouchDown]:
        """manipulator -> its last touch-down ({} when none was made)."""
        if not self.path.is_file():
            return {}
        try:
            doc = tomllib.loads(self.path.read_text(encoding="utf-8-sig"))
        except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ParameterError(f"glass heights {self.path}: {exc}; delete it and touch down again "
                                 "(fibrobot touch-down)") from exc
        out = {}
        for name, table in doc.items():
            where = f"glass heights {self.path} [{name}]"
            if not isinstance(table, dict):
                raise ParameterError(f"{where}: not a table")
            unknown = sorted(set(table) - _KEYS)
            if unknown:
                raise ParameterError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(sorted(_KEYS))}")
            missing = sorted(_KEYS - set(table))
            if missing:
                raise ParameterError(f"{where}: missing {', '.join(missing)}")
            contact = table["contact_um"]
            if not (isinstance(contact, list) and len(contact) == 3
                    and all(isinstance(v, (int, float)) for v in contact)):
                raise ParameterError(f"{where}: contact_um must be three numbers (µm), got {contact!r}")
            out[name] = TouchDown(name, tuple(float(v) for v in contact), float(table["expected_contact_z_um"]),
                                  str(table["measured_at"]))
        return out

    def save(self, touch_downs: dict[str, TouchDown]) -> Path:
        """These touch-downs kept, with the others' already stored."""
        kept = {**self.load(), **touch_downs}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            text = tomli_w.dumps({n: t.to_document() for n, t in sorted(kept.items())})
            return write_text_atomically(self.path, text)
        except OSError as exc:
            raise ParameterError(f"cannot save the glass heights in {self.path}: {exc.strerror or exc}") from exc
