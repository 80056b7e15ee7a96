"""A simulated end-effector channel of the MCS: an SG-06-EX-type gripper driven by voltage.

The gripper has no position sensor.  The controller knows only the voltage it applies (``MGOA``
/ ``MGOR`` set it, ramping at the command's speed; ``GGO`` reads it back), and the jaws' opening
follows that voltage through the gripper's own physical curve (:data:`SG06_OPENING`, this
simulated gripper's, which the rig profile's calibration table only approximates).  Something
between the jaws stops them where it is met (the channel's ``obstacle``, as for a positioner)
while the voltage goes on to its target: the channel then reads the voltage asked for, the jaws
sit on the fiber.  The opening, in nm, is the channel's ``phys`` (the truth, off the wire).

Wire form (HARDWARE.md; [V] ALBA's client, [I] inferred):
``MGOA<ch>,<value>,<speed>`` value 0..22500 (1/100 V; 0 = the gripper at rest, open),
speed 1..225000 (1/100 V per s) [V]; ``MGOR<ch>,<diff>,<speed>`` the same relative [V: the
SDK's GotoGripperOpeningRelative; the ASCII name by the MPA/MPR pattern, I]; ``GGO<ch>`` ->
``:GO<ch>,<value>`` [V: the value after the comma; the tag GO, I]; ``GCT<ch>`` -> ``:CT<ch>,1``
(1 = end effector) [V]; ``GS<ch>`` -> 8 ("opening", the SDK's SA_OPENING_STATUS) while the
voltage ramps, 0 once there [I]; positioner commands on such a channel -> error 129 (no sensor
present) [I]; gripper commands on a positioner's channel -> error 145 (wrong end effector
type) [I].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

COMMANDS = frozenset({"MGOA", "MGOR", "GGO"})
MAX_VALUE = 22_500  # 1/100 V: the highest opening value (ALBA's client: 0 .. 22500)
MAX_SPEED = 225_000  # 1/100 V per s (ALBA's client: 1 .. 225000)
OPENING_STATUS = 8
#: this simulated SG-06-EX's jaws: opening (µm) against the voltage applied (1/100 V), a little
#: curved, closed at about 99.6 V and pressed together above (assumed: the shape of a piezo
#: gripper's stroke; the rig profile's table is a calibration of it, not a copy)
SG06_OPENING = ((0.0, 1003.0), (2500.0, 752.0), (5000.0, 498.0), (7500.0, 247.0), (10_000.0, -4.0))


@dataclass
class SimEndEffector:
    """The voltage side of an end-effector channel: applied ``value`` ramping to ``target`` at
    ``speed`` (1/100 V, per s); ``curve``: (value, opening µm) pairs of the jaws' own stroke."""

    value: float = 0.0
    target: float = 0.0
    speed: float = 1.0
    curve: tuple[tuple[float, float], ...] = SG06_OPENING

    def opening_nm(self, value: float | None = None) -> float:
        """Where the jaws are for this voltage with nothing between them (never below closed)."""
        v, um = np.array(self.curve).T
        return max(0.0, float(np.interp(self.value if value is None else value, v, um))) * 1000.0


def advance(ch, dt: float, step_to) -> bool:
    """Ramp the channel's voltage over ``dt`` seconds and move the jaws after it (``step_to``: the
    simulator's obstacle-aware step).  True when the ramp has just reached its target."""
    eff = ch.effector
    if ch.status != OPENING_STATUS:
        return False
    gap = eff.target - eff.value
    step = eff.speed * dt
    eff.value = eff.target if abs(gap) <= step else eff.value + (step if gap > 0 else -step)
    step_to(ch, eff.opening_nm())
    if eff.value == eff.target:
        ch.status = 0
        return True
    return False


def command(name: str, i: int, ch, a: list[int]) -> str:
    """The reply to channel command ``name`` on an end-effector channel, or to a gripper command
    on any channel."""
    eff = ch.effector
    if eff is None:
        return f":E{i},145"  # a gripper command to a positioner
    if name == "GCT":
        return f":CT{i},1"
    if name == "GS":
        return f":S{i},{ch.status}"
    if name == "GGO":
        return f":GO{i},{round(eff.value)}"
    if name == "S":
        eff.target, ch.status = eff.value, 0
        return f":E{i},0"
    if name in ("MGOA", "MGOR"):
        value, speed = a
        target = value if name == "MGOA" else eff.value + value
        if not (0 <= target <= MAX_VALUE and 1 <= speed <= MAX_SPEED):
            return f":E{i},7"
        eff.target, eff.speed, ch.status = float(target), float(speed), OPENING_STATUS
        return f":E{i},0"
    return f":E{i},129"  # a positioner's command: no sensor here
