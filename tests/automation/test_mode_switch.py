"""Switching modes on an open rig: dry fiber and bond share Fibrobot II; the wet mode is Fibrobot I's."""

from __future__ import annotations

import pytest

from fibrobot_core.errors import BadInputError


def test_dry_fiber_switches_to_bond_on_the_same_rig_and_wet_is_refused_with_what_to_do(dry_rig):
    dry_rig.set_mode("bond")
    assert dry_rig.mode == "bond" and not dry_rig.missing and "W" in dry_rig.frames
    assert dry_rig._at_ready  # the simulated rig's grippers (W too) wait at their ready positions
    with pytest.raises(BadInputError, match="restart with --mode wet"):
        dry_rig.set_mode("wet")
    assert dry_rig.mode == "bond"  # unchanged
