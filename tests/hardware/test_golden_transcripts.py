"""Golden transcripts: what the real driver puts on the wire, line by line,
for the operations a rig engineer will compare against a serial-port sniffer
log of the real controller.  Each file in ``golden/`` holds ``> command`` and
``< reply`` lines; a change to the driver that changes the wire shows up here
as a diff.  Regenerate (then read the diff!) with FIBROBOT_UPDATE_GOLDEN=1.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fibrobot_core.errors import ControllerError
from fibrobot_core.hardware.axes import LinearAxis, RotaryAxis, SoftLimits
from tests.hardware.conftest import simulated_unit

GOLDEN = Path(__file__).parent / "golden"


def _record(sim, start: int) -> str:
    lines = []
    for command, reply in sim.log[start:]:
        lines.append("> " + command.decode().strip())
        if reply:
            lines.extend("< " + r for r in reply.decode().strip().splitlines())
    return "\n".join(lines) + "\n"


def _linear_move(clock, sim, ctl):
    axis = LinearAxis("N.x", ctl, 0, SoftLimits(-10_000, 10_000), clock=clock, speed=1000.0)
    axis.apply_speed()
    axis.move_to_um(250.0).wait()


def _jog(clock, sim, ctl):
    axis = LinearAxis("N.y", ctl, 1, SoftLimits(-10_000, 10_000), clock=clock, speed=1000.0)
    axis.move_by_um(-40.0).wait()


def _rotary_move(clock, sim, ctl):
    axis = RotaryAxis("rotary", ctl, 5, SoftLimits(-180, 180), clock=clock, speed=30.0)
    axis.apply_speed()
    axis.move_to_deg(12.5).wait()


def _stop_all(clock, sim, ctl):
    assert ctl.stop_all() == []


def _find_reference(clock, sim, ctl):
    ctl.find_reference(2)
    clock.sleep(5.0)
    assert ctl.is_referenced(2)


def _controller_error(clock, sim, ctl):
    with pytest.raises(ControllerError):
        ctl.move_absolute(0, 15_000_000)  # beyond the positioner's travel: the controller refuses


CASES = {
    "linear_move": (0, _linear_move),
    "jog": (0, _jog),
    "rotary_move": (1, _rotary_move),
    "stop_all": (0, _stop_all),
    "find_reference": (0, _find_reference),
    "controller_error": (0, _controller_error),
}


def test_startup_transcript():
    with simulated_unit(1) as (_clock, sim, _ctl):
        _compare("startup_unit1", _record(sim, 0))


@pytest.mark.parametrize("name", sorted(CASES))
def test_transcript(name):
    unit, run = CASES[name]
    with simulated_unit(unit) as (clock, sim, ctl):
        start = len(sim.log)
        run(clock, sim, ctl)
        _compare(name, _record(sim, start))


def _compare(name: str, text: str) -> None:
    path = GOLDEN / f"{name}.txt"
    if os.environ.get("FIBROBOT_UPDATE_GOLDEN") == "1":
        path.write_text(text, encoding="utf-8")
    assert path.exists(), f"no golden transcript {path.name}; run with FIBROBOT_UPDATE_GOLDEN=1 and review it"
    assert text == path.read_text(encoding="utf-8")
