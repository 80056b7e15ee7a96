"""Referencing after power-up (issue 16): the simulated controllers power up as real ones do --
positions unknown, absolute moves refused -- and the rig finds the reference marks in the profile's
order (the Z axes first, searching upward), stoppable; the keep-alive watchdog is set at connection
and a live host's heartbeat keeps it from firing, while a host that goes silent has the axes stopped."""

from __future__ import annotations

import pytest

from fibrobot_core.errors import DeviceError, NotReferenced, ProfileError
from fibrobot_core.hardware.profile import load_profile, profile_from_mapping
from fibrobot_core.sim.devices import SimulatedDevices


@pytest.fixture
def powered_up():
    d = SimulatedDevices.open(load_profile(), reference=False)
    yield d
    d.close()


def _frm_channels(unit) -> list[int]:
    return [int(line.decode()[4:].split(",")[0]) for line in unit.received if line.startswith(b":FRM")]


def test_a_rig_powered_up_knows_no_position_and_refuses_absolute_moves(powered_up):
    rig = powered_up.rig
    assert sorted(rig.unreferenced()) == sorted(rig.axes)
    n = len(powered_up.units["mcs0"].received)
    with pytest.raises(NotReferenced, match="reference"):
        rig.axes["N.x"].move_to_um(100.0)
    assert not any(line.startswith(b":MPA") for line in list(powered_up.units["mcs0"].received)[n:])


def test_referencing_finds_every_mark_z_axes_first_and_upward(powered_up):
    rig, units = powered_up.rig, powered_up.units
    z_channels = {rig.profile.axis(f"{m}.z").channel for m in "NSW"}
    z_heights: list[float] = []

    def watch() -> None:  # at every poll: where N.z physically is (the simulator's truth)
        z_heights.append(units["mcs0"].read_channel(rig.profile.axis("N.z").channel))

    groups = []
    done = rig.reference(check=watch, on_group=lambda names, k, n: groups.append(names))
    assert groups[0] == ("N.z", "S.z", "W.z")
    assert set(_frm_channels(units["mcs0"])[:3]) == z_channels  # the tips up before anything moves sideways
    assert z_heights[1] > z_heights[0]  # upward first (the axis's +z; the profile's direction is +1)
    assert all(a.referenced for a in done) and {a.axis for a in done} == set(rig.axes)
    assert rig.unreferenced() == []
    lift = rig.profile.reference_raise_z_um
    for a in done:  # auto-zero: the mark (the middle of the travel) reads 0; the Z axes raised from it
        assert a.position == pytest.approx(lift if a.axis.endswith(".z") else 0.0, abs=1e-3)
        assert rig.axes[a.axis].position() == pytest.approx(a.position, abs=1e-3)
    assert rig.axes["N.x"].move_to_um(100.0).wait() == pytest.approx(100.0)


def test_positions_after_referencing_are_the_same_after_a_power_cycle(powered_up):
    rig, unit = powered_up.rig, powered_up.units["mcs0"]
    rig.reference(["N.x"])
    rig.axes["N.x"].move_to_um(1234.0).wait()
    truth = unit.channels[0].phys
    unit.power_cycle()
    rig.controllers["mcs0"].reconnect()
    assert rig.axes["N.x"].position_um() == 0.0  # the power-up read-out, wherever it stands
    rig.reference(["N.x"])
    rig.axes["N.x"].move_to_um(1234.0).wait()
    assert unit.channels[0].phys == pytest.approx(truth, abs=1.0)  # the same place, to 1 nm


def test_a_stop_during_referencing_stops_the_searching_axes(powered_up):
    rig, unit = powered_up.rig, powered_up.units["mcs0"]
    polls = []

    def stop_at_fifth_poll() -> None:
        polls.append(1)
        if len(polls) == 5:
            raise RuntimeError("STOP ALL pressed")

    with pytest.raises(RuntimeError, match="STOP ALL"):
        rig.reference(check=stop_at_fifth_poll)
    z = [unit.channels[rig.profile.axis(f"{m}.z").channel] for m in "NSW"]
    assert all(ch.status == 0 for ch in z)  # stopped where they were, not searching on
    assert not any(ch.referenced for ch in z)
    assert len(_frm_channels(unit)) == 3  # the x and y axes never started


def test_a_search_that_gives_up_at_an_end_stop_is_named(powered_up):
    rig = powered_up.rig
    unit = powered_up.units["mcs0"]
    unit.channels[rig.profile.axis("N.x").channel].mark = 50_000_000.0  # beyond the travel: never found
    with pytest.raises(DeviceError, match=r"N\.x.*reference"):
        rig.reference(["N.x"])


def test_the_profile_sets_the_order_and_each_axis_s_direction():
    data = _profile_data()
    data["referencing"] = {"order": [["N.z"], ["N.x", "N.y"]]}
    data["axes"]["N.x"]["reference"] = "backward"
    p = profile_from_mapping(data, "P.toml")
    assert p.reference_order()[:2] == (("N.z",), ("N.x", "N.y"))
    assert p.reference_order()[2][0] == "S.x"  # the rest follow in the profile's order
    assert p.axis("N.x").reference_code == 1
    data["referencing"] = {"order": [["N.q"]]}
    with pytest.raises(ProfileError, match=r"referencing\.order.*N\.q.*not an axis"):
        profile_from_mapping(data, "P.toml")
    data["referencing"] = {"order": [["N.z"]]}
    data["axes"]["N.x"]["reference"] = "sideways"
    with pytest.raises(ProfileError, match=r"N\.x.*reference"):
        profile_from_mapping(data, "P.toml")


def test_the_z_axes_are_raised_from_their_marks_before_the_next_group_and_the_profile_sets_how_far(powered_up):
    rig, unit = powered_up.rig, powered_up.units["mcs0"]
    assert rig.profile.reference_raise_z_um == 1000.0
    nz = rig.profile.axis("N.z").channel
    at_first_xy = []

    def watch() -> None:  # N.z's physical position when the x / y searches have begun
        if any(ch != nz and ch in (0, 1) for ch in _frm_channels(unit)) and not at_first_xy:
            at_first_xy.append(unit.channels[nz].truth())

    rig.reference(check=watch)
    assert at_first_xy and at_first_xy[0] == pytest.approx(1000.0 * 1000, abs=5.0)  # nm: up before x, y move
    data = _profile_data()
    data["referencing"] = {"raise_z_um": 0}
    assert profile_from_mapping(data, "P.toml").reference_raise_z_um == 0.0
    for bad in (-5, "high", 50000):
        data["referencing"] = {"raise_z_um": bad}
        with pytest.raises(ProfileError, match=r"referencing\.raise_z_um"):
            profile_from_mapping(data, "P.toml")


def test_a_gripper_s_search_is_not_blocked_by_a_fiber_arched_under_the_jaws_at_the_mark():
    """Sample 182 has a fiber arched up to 158 µm high beside S's tip, whose Z mark lies 150 µm above the
    glass: left at the mark, S's jaws close on it while searching their mark (the simulated jaws meet what
    lies between them); raised first, every axis is referenced."""
    import dataclasses

    from fibrobot_core.station.station import Station

    profile = load_profile()
    low = Station("dry-fiber", profile=dataclasses.replace(profile, reference_raise_z_um=0.0), seed=182,
                  bring_up=True)
    try:
        with pytest.raises(DeviceError, match=r"gripper\.S: the reference mark was not found"):
            low.reference()
    finally:
        low.close()
    raised = Station("dry-fiber", profile=profile, seed=182, bring_up=True)
    try:
        done = raised.reference()
        assert raised.rig.unreferenced() == [] and len(done) == len(raised.rig.axes)
    finally:
        raised.close()


def _profile_data() -> dict:
    import tomllib

    from fibrobot_core.hardware.profile import DEFAULT_PROFILE
    return tomllib.loads(DEFAULT_PROFILE.read_text())


def test_the_keep_alive_is_set_and_a_live_host_never_trips_it(powered_up):
    rig, unit = powered_up.rig, powered_up.units["mcs0"]
    assert unit.keep_alive_ms == rig.profile.controllers[0].keep_alive_ms == 2000
    rig.reference(["N.x"])
    rig.clock.sleep(30.0)  # half a minute of simulated time without a command of the procedure's
    assert unit.keep_alive_trips == 0
    assert rig.heartbeats["mcs0"].beats >= 30 / rig.heartbeats["mcs0"].period_s - 1


def test_a_host_that_goes_silent_has_the_axes_stopped(powered_up):
    rig, unit = powered_up.rig, powered_up.units["mcs0"]
    rig.reference(["N.x"])
    rig.axes["N.x"].set_speed(100.0)
    rig.axes["N.x"].move_to_um(5000.0)  # 50 s at 100 µm/s
    for beat in rig.heartbeats.values():
        beat.stop()  # the host dies mid-move
    rig.clock.sleep(20.0)
    at_um = unit.read_channel(0) / 1000.0
    assert unit.keep_alive_trips == 1
    assert at_um == pytest.approx(100.0 * 2.0, abs=5.0)  # stopped 2 s (K2000) after the last command
    rig.clock.sleep(10.0)
    assert unit.read_channel(0) / 1000.0 == pytest.approx(at_um)


def test_a_heartbeat_that_waits_for_a_lost_reply_costs_the_sleeper_no_time(powered_up):
    """On the virtual clock the heartbeat runs beside the sleeping procedure, as its own thread does on a
    real rig: a heartbeat whose reply is lost (a line timeout) does not lengthen a camera's or a move's wait."""
    from fibrobot_core.sim.mcs_simulator import Faults

    rig, unit = powered_up.rig, powered_up.units["mcs0"]
    unit.set_faults(Faults(drop_reply=1.0))  # every reply lost: each beat waits the line's timeout
    t0 = rig.clock.now()
    rig.clock.sleep(2.0)
    assert rig.clock.now() == pytest.approx(t0 + 2.0)
    assert rig.heartbeats["mcs0"].failures >= 4  # the beats were sent, and met the lost replies
