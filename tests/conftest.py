from __future__ import annotations

from pathlib import Path

import pytest

from fibrobot_core.calibration.run import CalibrationSettings

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"
SAMPLE_IMAGE = ROOT / "resources" / "sample_fibers.png"

REAL_FIBER_IMAGES = sorted(
    p for p in (SHARED_DATA / "fibers").glob("*/*") if p.suffix.lower() in (".tif", ".png", ".jpg")
) if SHARED_DATA.exists() else []


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.exists():
        pytest.skip("../shared/data is not beside the project")
    return SHARED_DATA


# -- calibrated simulated rigs (sequence and GUI tests): calibrated once per session, with a
# smaller grid than the default for speed, into store folders each test's bench loads
FAST_CALIBRATION = CalibrationSettings(grid=(3, 3, 3), validation=(3, 3, 2))


def _calibrated(tmp_path_factory, mode: str):
    from fibrobot_core.automation.autograsp import Autograsp
    from fibrobot_core.calibration.store import CalibrationStore

    folder = tmp_path_factory.mktemp(f"cal-{mode}")
    auto = Autograsp(mode, calibration_settings=FAST_CALIBRATION)
    try:
        store = CalibrationStore(folder)
        for cal in auto.calibrations.values():
            store.save(cal.document)
    finally:
        auto.close()
    return folder


@pytest.fixture(scope="session")
def top_calibration(tmp_path_factory):
    """Fibrobot I (one top camera): N and S."""
    return _calibrated(tmp_path_factory, "wet")


@pytest.fixture(scope="session")
def stereo_calibration(tmp_path_factory):
    """Fibrobot II (two tilted cameras): N, S and W, with the rotary axis."""
    return _calibrated(tmp_path_factory, "bond")
