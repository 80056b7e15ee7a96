from __future__ import annotations

from pathlib import Path

import pytest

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
