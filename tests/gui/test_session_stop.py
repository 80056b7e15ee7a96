"""STOP ALL while the application is still opening the rig (issue "operator trust", item 4)."""

from __future__ import annotations


def test_stop_all_during_the_opening_stops_it_and_resume_lets_it_open_again(qtbot, stereo_calibration, catch):
    from fibrobot_gui.session import RigSession

    session = RigSession(mode="dry-fiber", calibration=stereo_calibration, seed=3, live_hz=5.0, fast_sim=True)
    try:
        with catch(session.error, 60000) as failed:
            session.start()
            problems = session.stop_all()  # before the rig is open: latched, and the opening ends
        assert problems == ["the rig is not open yet: it is stopped as soon as it is"]
        assert "stopped (STOP ALL pressed)" in failed.args[0]
        assert session.station is None
        with catch(session.resumed):
            session.resume()
        with catch(session.opened, 60000):
            session.reconnect()  # (Rig > Reconnect: the rig did not open, so it opens now)
        assert session.station is not None and not session.station.stopped
    finally:
        session.shutdown()
