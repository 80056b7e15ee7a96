"""A simulated force sensor on an end-effector channel of the MCS.

The load on it comes from a callback, ``load_uN() -> float`` (0 by default; the simulated rig
sets it when something pulls or pushes on the gripper it sits on).  What it reads is that load
plus the sensor's own physics: an offset (what it reads unloaded at power-up), a linear drift on
the simulated clock, Gaussian noise, saturation at its range, and the controller's quantisation
to 1/10 µN.  ``SZF`` makes the present reading the zero (noise included: one sample, as a
controller would take it).

Wire form (docs/hardware.md, "Force sensors"; [V] ALBA-Synchrotron's client, [I] inferred):
``GF<ch>`` -> ``:F<ch>,<value>``, the value in 1/10 µN [V: the command and the unit of ALBA's
docstring; the tag F, I]; ``SZF<ch>`` -> ``:E<ch>,0`` [V: ALBA]; ``GCT<ch>`` -> ``:CT<ch>,1``
(end effector) [V]; ``GS<ch>`` -> 0, ``S<ch>`` acknowledged [I]; a positioner's command on the
channel -> 129 (no sensor present), a gripper's -> 145 (wrong end effector type), and ``GF`` /
``SZF`` on any other channel -> 145 [I, as sim/end_effector.py].  Saturation: the reading
(after the zero) is clipped at ± the range [I].
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass, field

COMMANDS = frozenset({"GF", "SZF"})
GRIPPER_COMMANDS = frozenset({"MGOA", "MGOR", "GGO"})
UNIT_UN = 0.1  # the controller's unit: 1/10 µN
I32 = 2**31 - 1


def no_load() -> float:
    return 0.0


@dataclass
class SimForceSensor:
    """``noise_uN``: σ of the Gaussian noise; ``drift_uN_per_s``: on the simulated clock from
    ``t0_s``; ``offset_uN``: the reading unloaded at power-up; ``range_uN``: where it saturates."""

    load_uN: Callable[[], float] = no_load
    noise_uN: float = 0.5
    drift_uN_per_s: float = 0.02
    offset_uN: float = 20.0
    range_uN: float = 20_000.0
    seed: int = 0
    t0_s: float = 0.0
    zero_uN: float = 0.0  # what SZF made read 0
    _rng: random.Random = field(init=False, repr=False)

    def __post_init__(self):
        self._rng = random.Random(self.seed)

    def signal_uN(self, now_s: float) -> float:
        """What the sensor measures now, before the zero and the clipping."""
        noise = self._rng.gauss(0.0, self.noise_uN) if self.noise_uN > 0 else 0.0
        return float(self.load_uN()) + self.offset_uN + self.drift_uN_per_s * (now_s - self.t0_s) + noise

    def reading(self, now_s: float) -> int:
        """GF's value: the force after the zero, clipped at the range, in 1/10 µN."""
        value = min(max(self.signal_uN(now_s) - self.zero_uN, -self.range_uN), self.range_uN)
        return max(-I32, min(I32, round(value / UNIT_UN)))

    def tare(self, now_s: float) -> None:
        self.zero_uN = self.signal_uN(now_s)

    def power_cycle(self) -> None:
        self.zero_uN = 0.0  # the tare is the controller's: lost with its power


def command(name: str, i: int, ch, a: list[int], now_s: float) -> str:
    """The reply to ``name`` on a force sensor's channel, or to GF / SZF on any channel."""
    sensor = ch.force
    if sensor is None:
        return f":E{i},145"  # a force command to a positioner or a gripper: wrong end effector type
    if name == "GF":
        return f":F{i},{sensor.reading(now_s)}"
    if name == "SZF":
        sensor.tare(now_s)
        return f":E{i},0"
    if name == "GCT":
        return f":CT{i},1"
    if name == "GS":
        return f":S{i},0"
    if name == "S":
        return f":E{i},0"
    if name in GRIPPER_COMMANDS:
        return f":E{i},145"
    return f":E{i},129"  # a positioner's command: no sensor here
