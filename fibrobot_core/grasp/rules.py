"""Rule results: what every grasp decision carries to explain itself.

A rule that compares a measured value with a threshold carries the
threshold too, and which side of it passes (``at_least``: the value must
reach it, else stay under it), so that its margin can be traced to the
cycle's outcome (:mod:`fibrobot_core.analysis.rule_outcomes`): ``slack`` is
the distance to the threshold in the rule's unit, positive on the passing
side; ``noise`` (where the rule's measurement noise is known, the wet
rules') gives the margin in noise units as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class RuleResult:
    """One rule's verdict on an object: the measured value and its unit
    (angles in degrees, lengths in µm), and the threshold it was held to."""

    name: str
    passed: bool
    value: Any
    unit: str
    threshold: float | None = None
    at_least: bool = True  # passes when value >= threshold (False: value <= threshold)
    noise: float | None = None  # the value's measurement noise, in its unit (None: not known)

    @property
    def slack(self) -> float | None:
        """Distance to the threshold in the rule's unit, positive when passing (None: no threshold)."""
        if self.threshold is None or isinstance(self.value, (bool, str)) or self.value is None:
            return None
        d = float(self.value) - float(self.threshold)
        return d if self.at_least else -d

    @property
    def noise_margin(self) -> float | None:
        """The slack in units of the measurement noise (None where the noise is not known)."""
        s = self.slack
        return None if s is None or not self.noise else s / self.noise

    def to_dict(self) -> dict[str, Any]:
        value = round(self.value, 3) if isinstance(self.value, float) else self.value
        out = {"name": self.name, "passed": self.passed, "value": value, "unit": self.unit}
        if self.slack is not None:
            out.update(threshold=round(float(self.threshold), 3), at_least=self.at_least,
                       slack=round(self.slack, 3))
            if self.noise_margin is not None:
                out["noise_margin"] = round(self.noise_margin, 3)
        return out


def first_failed(rules: list[RuleResult]) -> str | None:
    for rule in rules:
        if not rule.passed:
            return rule.name
    return None
