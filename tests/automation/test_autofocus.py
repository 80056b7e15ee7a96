"""Autofocus on the sample plane, on the simulated rig's realistic cameras (Mono12, noise, hot pixels):
within a quarter of the depth of field of the simulator's truth, at two zooms; cancelled by the stop."""

from __future__ import annotations

import pytest

from fibrobot_core.automation.autofocus import Autofocus, focus_centre, sharpness
from fibrobot_core.errors import BadInputError
from fibrobot_core.sim.rig import SAMPLE_HEIGHT_UM, SimulatedRig


@pytest.fixture(scope="module")
def sim():
    rig = SimulatedRig(zoom=2.0)
    yield rig
    rig.close()


@pytest.mark.parametrize("zoom", [2.0, 3.3])
def test_autofocus_finds_the_sample_plane_within_a_quarter_of_the_depth_of_field(sim, zoom):
    optics = sim.rig.optics
    optics.set_zoom(zoom)
    optics.move_focus(8000)  # far out of focus to begin with
    optics.wait_idle(sim.clock)
    assert sim.cameras[0].significant_bits == 12  # the realistic camera
    sweep = Autofocus(optics, sim.cameras[:1], sim.clock).run()
    truth = sim.focus.steps_for_plane(SAMPLE_HEIGHT_UM)
    quarter_dof_steps = sim.focus.depth_of_field_um(zoom) / 4 / sim.focus.um_per_step
    assert abs(sweep.in_focus_steps - truth) <= quarter_dof_steps
    assert optics.focus_steps() == sweep.in_focus_steps  # left in focus


def test_every_frame_is_taken_after_the_focus_stood_still(sim):
    optics = sim.rig.optics
    optics.set_zoom(2.0)
    optics.wait_idle(sim.clock)
    seen = []
    cam = sim.cameras[0]
    real_grab = cam.grab

    def grab(*a, **k):
        seen.append((optics.navitar.is_idle(optics.navitar.focus_motor), optics.focus_steps()))
        return real_grab(*a, **k)

    cam.grab = grab
    try:
        Autofocus(optics, [cam], sim.clock).run()
    finally:
        del cam.grab
    assert seen and all(idle for idle, _ in seen)


def test_a_stop_during_the_sweep_ends_it_before_the_next_move(sim):
    calls = {"n": 0}

    class Stop(Exception):
        pass

    def check():
        calls["n"] += 1
        if calls["n"] == 4:
            raise Stop("stopped")

    optics = sim.rig.optics
    with pytest.raises(Stop):
        Autofocus(optics, sim.cameras[:1], sim.clock, check=check).run()
    at = optics.focus_steps()
    sim.clock.sleep(1.0)
    assert optics.focus_steps() == at  # nothing moved after the stop


def test_a_flat_curve_is_refused_with_what_to_do():
    with pytest.raises(BadInputError, match="nothing sharp in view"):
        focus_centre({0: 100.0, 1000: 100.5, 2000: 100.2})
    with pytest.raises(BadInputError, match="not bracketed"):
        focus_centre({0: 10.0, 1000: 50.0, 2000: 100.0})


def test_sharpness_ignores_hot_pixels():
    import numpy as np

    rng = np.random.default_rng(0)
    flat = np.full((200, 200), 100, dtype=np.uint16)
    hot = flat.copy()
    hot.flat[rng.choice(hot.size, 40, replace=False)] = 4095
    assert sharpness(hot) == pytest.approx(sharpness(flat), abs=1e-6)
