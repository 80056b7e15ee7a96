from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

import pytest

# the session-wide fixtures too (made before any test's own folder): never the user's data folder
os.environ["FIBROBOT_DATA_DIR"] = tempfile.mkdtemp(prefix="fibrobot-test-data-")

from fibrobot_core.calibration.run import CalibrationSettings

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"
SAMPLE_IMAGE = ROOT / "resources" / "sample_fibers.png"

REAL_FIBER_IMAGES = sorted(
    p for p in (SHARED_DATA / "fibers").glob("*/*") if p.suffix.lower() in (".tif", ".png", ".jpg")
) if SHARED_DATA.exists() else []


def write_real_profile(tmp_path: Path, urls: tuple[str, str], camera: str) -> Path:
    """Fibrobot II's profile naming "real" devices: the two controllers at ``urls`` (e.g. the
    simulator served over TCP), no zoom optics, no light drivers (the lights set by hand), the cameras as
    ``camera`` says (e.g. a replay)."""
    text = (ROOT / "fibrobot_core" / "hardware" / "rigs" / "fibrobot2_sim.toml").read_text(encoding="utf-8")
    lights = text.index("# The lights:")
    text = text[:lights] + text[text.index("[[cameras]]", lights):]
    reference = text.index("# A stiff two-axis reference")  # (its DAQ is the simulator's)
    text = text[:reference] + text[text.index("[axes]", reference):]
    text = text.replace('url = "sim"            # the Navitar', 'enabled = false  # the Navitar', 1)
    text = text.replace('url = "sim"\nsim_unit = 0', f'url = "{urls[0]}"', 1)
    text = text.replace('url = "sim"\nsim_unit = 1', f'url = "{urls[1]}"', 1)
    text = text.replace('source = "sim"', camera)
    path = tmp_path / "real.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(autouse=True)
def _own_data_folder(tmp_path, monkeypatch):
    """Every test keeps its calibrations, imaging profiles and runs in a folder of its own, never in
    the user's data folder (the station's default)."""
    monkeypatch.setenv("FIBROBOT_DATA_DIR", str(tmp_path / "fibrobot-data"))
def stop_process(proc: subprocess.Popen, timeout_s: float = 10.0) -> int:
    """Stop a child process and return its exit status: SIGTERM, then SIGKILL
    if it has not ended within ``timeout_s``.  Not SIGINT: a pytest started
    from a background shell hands its children an ignored SIGINT."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for stream in (proc.stdin, proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()
    return proc.returncode


@pytest.fixture
def spawn():
    """``spawn(args, **popen_kwargs)`` starts a child process; whatever the test's
    outcome, every child still running at its end is stopped (:func:`stop_process`)."""
    children: list[subprocess.Popen] = []

    def start(*args, **kwargs) -> subprocess.Popen:
        proc = subprocess.Popen(*args, **kwargs)
        children.append(proc)
        return proc

    yield start
    for proc in children:
        stop_process(proc)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.exists():
        pytest.skip("../shared/data is not beside the project")
    return SHARED_DATA


# -- calibrated simulated rigs (sequence and GUI tests): calibrated once per session, with a
# smaller grid than the default for speed, into store folders each test's bench loads
FAST_CALIBRATION = CalibrationSettings(grid=(3, 3, 3), validation=(3, 3, 2), distortion_grid=(0, 0))  # no sweep


def _calibrated(tmp_path_factory, mode: str):
    from fibrobot_core.calibration.store import CalibrationStore
    from fibrobot_core.station.station import Station

    folder = tmp_path_factory.mktemp(f"cal-{mode}")
    auto = Station(mode, calibration_settings=FAST_CALIBRATION)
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
