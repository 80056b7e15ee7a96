"""Where Fibrobot keeps its data: one folder per user, never "wherever the program was started".

Layout (``DataDir.root``; default the platform's user data folder,
e.g. ``~/.local/share/fibrobot`` on Linux; ``--data-dir`` or the
``FIBROBOT_DATA_DIR`` environment variable choose another)::

    calibrations/<rig>/         the calibration store of each rig (every zoom; the store filters by zoom)
    calibrations/<rig>/imaging/ the imaging profiles of each zoom (zoom-<z>x.toml)
    runs/                       run folders (<YYYYmmddTHHMMSS>_<mode>/) and the record (record.sqlite)
    presets/                    the lab's parameter presets (NAME.toml; fibrobot params --presets lists them)

``<rig>`` is the rig profile's name as a file-name slug.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

ENVIRONMENT_VARIABLE = "FIBROBOT_DATA_DIR"


def rig_slug(profile_name: str) -> str:
    """``"Fibrobot II (simulated)"`` -> ``"fibrobot-ii-simulated"``."""
    return re.sub(r"[^A-Za-z0-9]+", "-", profile_name).strip("-").lower() or "rig"


@dataclass(frozen=True)
class DataDir:
    root: Path

    @classmethod
    def default(cls) -> DataDir:
        chosen = os.environ.get(ENVIRONMENT_VARIABLE)
        if chosen:
            return cls(Path(chosen).expanduser())
        import platformdirs

        return cls(Path(platformdirs.user_data_dir("fibrobot", appauthor=False)))

    @classmethod
    def chosen(cls, folder: str | Path | None) -> DataDir:
        """``--data-dir`` if given, else the default."""
        return cls(Path(folder).expanduser()) if folder else cls.default()

    def calibrations(self, profile_name: str) -> Path:
        return self.root / "calibrations" / rig_slug(profile_name)

    def imaging(self, profile_name: str) -> Path:
        return self.calibrations(profile_name) / "imaging"

    def force_calibrations(self, profile_name: str) -> Path:
        """The rig's force sensors' calibrations (fibrobot_core.calibration.force), with their history."""
        return self.calibrations(profile_name) / "force"

    @property
    def runs(self) -> Path:
        return self.root / "runs"

    @property
    def presets(self) -> Path:
        return self.root / "presets"
