"""Benches for the sequence tests, each on a calibrated simulated rig
(the calibrations: ``top_calibration`` and ``stereo_calibration`` in tests/conftest.py)."""

from __future__ import annotations

import pytest


@pytest.fixture
def wet_rig(top_calibration):
    from fibrobot_core.station.station import Station

    auto = Station("wet", calibration=top_calibration)
    yield auto
    auto.close()


@pytest.fixture
def dry_rig(stereo_calibration):
    from fibrobot_core.station.station import Station

    auto = Station("dry-fiber", calibration=stereo_calibration)
    yield auto
    auto.close()


@pytest.fixture
def bond_rig(stereo_calibration):
    from fibrobot_core.station.station import Station

    auto = Station("bond", calibration=stereo_calibration)
    yield auto
    auto.close()
