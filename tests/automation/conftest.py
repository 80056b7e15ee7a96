"""Calibrated simulated rigs for the sequence tests: each rig is calibrated
once per session (with a smaller grid than the default, for speed) and the
calibrations kept in a store folder that every test's bench loads."""

from __future__ import annotations

import pytest

from fibrobot_core.calibration.run import CalibrationSettings

FAST_CALIBRATION = CalibrationSettings(grid=(3, 3, 3), validation=(3, 3, 2),
                                       rotary_angles_deg=(-20.0, -10.0, 0.0, 10.0, 20.0))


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


@pytest.fixture
def wet_rig(top_calibration):
    from fibrobot_core.automation.autograsp import Autograsp

    auto = Autograsp("wet", calibration=top_calibration)
    yield auto
    auto.close()


@pytest.fixture
def dry_rig(stereo_calibration):
    from fibrobot_core.automation.autograsp import Autograsp

    auto = Autograsp("dry-fiber", calibration=stereo_calibration)
    yield auto
    auto.close()


@pytest.fixture
def bond_rig(stereo_calibration):
    from fibrobot_core.automation.autograsp import Autograsp

    auto = Autograsp("bond", calibration=stereo_calibration)
    yield auto
    auto.close()
