"""Rule results: what every grasp decision carries to explain itself."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class RuleResult:
    """One rule's verdict on an object: the measured value and its unit
    (angles in degrees, lengths in µm)."""

    name: str
    passed: bool
    value: Any
    unit: str

    def to_dict(self) -> dict[str, Any]:
        value = round(self.value, 3) if isinstance(self.value, float) else self.value
        return {"name": self.name, "passed": self.passed, "value": value, "unit": self.unit}


def first_failed(rules: list[RuleResult]) -> str | None:
    for rule in rules:
        if not rule.passed:
            return rule.name
    return None
