"""A copy of a calibration store with its documents edited (the tests of what a loaded calibration is checked for)."""

from __future__ import annotations

import json


def edited_store(source, folder, edit=lambda doc: None):
    """A copy of the calibration store ``source`` in ``folder`` with ``edit(document)`` applied to every file."""
    folder.mkdir()
    for path in sorted(source.glob("*.json")):
        doc = json.loads(path.read_text(encoding="utf-8"))
        edit(doc)
        (folder / path.name).write_text(json.dumps(doc), encoding="utf-8")
    return folder
