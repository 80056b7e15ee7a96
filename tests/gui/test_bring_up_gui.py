"""The bring-up in the application (issue 16): `fibrobot --bring-up` opens the simulated rig as it powered
up, and the operator's Rig menu actions -- Reference all axes, Autofocus, Touch down -- bring it to a
successful Auto-grasp, as on a real rig (the calibrations are given here; making them is the wizard's
test, and the whole sequence with the calibration is tests/station/test_bring_up.py)."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow  # the application's window on the simulated rig


def test_the_rig_menu_brings_a_powered_up_rig_to_a_successful_cycle(open_window, qtbot, catch):
    w = open_window(seed=3, bring_up=True)
    state = w.session.state
    assert len(state.unreferenced) == 15
    assert not w.controls.auto_button.isEnabled() and "Reference" in w.controls.auto_button.toolTip()
    with catch(w.session.opened, 120000) as opened:
        assert w.reference(confirm=False)
    assert opened.args[0].unreferenced == ()
    qtbot.waitUntil(lambda: w.controls.auto_button.isEnabled(), timeout=10000)
    said = []
    w.session.status.connect(said.append)
    w.autofocus()
    qtbot.waitUntil(lambda: any(s.startswith("autofocus at zoom") and "in focus at" in s for s in said),
                    timeout=240000)
    with catch(w.session.opened, 240000):
        assert w.touch_down(confirm=False)
    assert not w.session.station.frames.guessed  # the cycles' heights are the glass measured now
    results = []
    w.session.finished.connect(results.append)
    for _ in range(3):
        n = len(results)
        w.session.autograsp()
        qtbot.waitUntil(lambda n=n: len(results) > n, timeout=240000)
        if results[-1].outcome == "success":
            break
    assert results[-1].outcome == "success", [r.outcome for r in results]
