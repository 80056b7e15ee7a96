"""Outcomes against rule margins: which grasp rules' thresholds the recorded cycles say to move.

Each recorded cycle (record schema 3) holds the chosen target's rules with
their measured values, thresholds and slacks (:class:`~fibrobot_core.grasp.rules.RuleResult`)
and its outcome.  Per rule, over the cycles that succeeded or failed:

- the success rate per bin of slack (quantile bins: each holds about as many
  cycles), so that a rule whose thin margins go with failures shows it;
- the threshold that would have excluded the most failures at the least cost
  in successes: among the measured values, the one maximising Youden's J,
  the share of the failures it excludes less the share of the successes it
  excludes (each outcome weighed by its own total: failures are rare when a
  rig mostly succeeds); ties go to the smallest change.
  Only a tighter threshold can be judged so: cycles a looser one would have
  let through were never run.

Pure computation on rows (no database, no devices).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

#: outcomes judged: the others (faults, aborts) say nothing about the rules
JUDGED = ("success", "failure")


@dataclass
class SlackBin:
    low: float  # slack, in the rule's unit (the bin holds low <= slack <= high)
    high: float
    cycles: int
    successes: int

    @property
    def success_rate(self) -> float | None:
        return self.successes / self.cycles if self.cycles else None


@dataclass
class RuleAdvice:
    """One rule over the recorded cycles: its bins, and the threshold the outcomes point to."""

    rule: str
    unit: str
    at_least: bool  # the rule passes when value >= threshold (else value <= threshold)
    threshold: float  # the one the cycles ran with (the most common, if they differ)
    cycles: int
    successes: int
    bins: list[SlackBin] = field(default_factory=list)
    suggested: float | None = None  # None: no tighter threshold excludes a larger share of the failures
    failures_excluded: int = 0
    successes_excluded: int = 0

    @property
    def failures(self) -> int:
        return self.cycles - self.successes

    @property
    def j(self) -> float:
        """Youden's J of the suggested threshold (0 without one): the share of the failures it excludes
        less the share of the successes."""
        if self.suggested is None or not self.failures:
            return 0.0
        return self.failures_excluded / self.failures - (self.successes_excluded / self.successes
                                                          if self.successes else 0.0)

    def to_dict(self) -> dict:
        def r(x):
            return None if x is None else round(float(x), 3)

        return {"rule": self.rule, "unit": self.unit, "at_least": self.at_least, "threshold": r(self.threshold),
                "cycles": self.cycles, "successes": self.successes, "failures": self.failures,
                "suggested_threshold": r(self.suggested), "j": r(self.j), "failures_excluded": self.failures_excluded,
                "successes_excluded": self.successes_excluded,
                "bins": [{"slack_low": r(b.low), "slack_high": r(b.high), "cycles": b.cycles, "successes": b.successes,
                          "success_rate": r(b.success_rate)} for b in self.bins]}


def observations(rows) -> dict[str, list[tuple[float, float, bool, bool, str]]]:
    """Per rule: (value, threshold, at_least, succeeded, unit) of every judged cycle that has it, from record
    rows (``outcome`` and ``rules`` -- JSON text or a list)."""
    out: dict[str, list] = {}
    for row in rows:
        if row.get("outcome") not in JUDGED or not row.get("rules"):
            continue
        rules = row["rules"] if isinstance(row["rules"], list) else json.loads(row["rules"])
        for rule in rules:
            value, threshold = rule.get("value"), rule.get("threshold")
            if threshold is None or isinstance(value, (bool, str)) or value is None:
                continue
            out.setdefault(rule["name"], []).append((float(value), float(threshold), bool(rule.get("at_least", True)),
                                                     row["outcome"] == "success", rule.get("unit", "")))
    return out


def advise(name: str, seen: list[tuple[float, float, bool, bool, str]], bins: int = 5) -> RuleAdvice:
    values = np.array([s[0] for s in seen])
    thresholds = np.array([s[1] for s in seen])
    ok = np.array([s[3] for s in seen])
    at_least = max({s[2] for s in seen}, key=[s[2] for s in seen].count)
    now = float(max(set(thresholds.tolist()), key=thresholds.tolist().count))
    side = 1.0 if at_least else -1.0
    slack = side * (values - thresholds)
    advice = RuleAdvice(name, seen[0][4], at_least, now, len(seen), int(ok.sum()))
    edges = np.unique(np.quantile(slack, np.linspace(0.0, 1.0, max(1, bins) + 1)))
    if len(edges) == 1:
        edges = np.array([edges[0], edges[0]])
    for k in range(len(edges) - 1):
        lo, hi = edges[k], edges[k + 1]
        inside = (slack >= lo) & ((slack <= hi) if k == len(edges) - 2 else (slack < hi))
        advice.bins.append(SlackBin(float(lo), float(hi), int(inside.sum()), int((inside & ok).sum())))
    # a tighter threshold t: at_least excludes value < t, else value > t
    n_fail, n_succ = int((~ok).sum()), int(ok.sum())
    best = (0.0, 0.0, None, 0, 0)  # (J, -change, t, failures excluded, successes excluded)
    for t in np.unique(values) if n_fail else ():
        excluded = values < t if at_least else values > t
        fails, succs = int((excluded & ~ok).sum()), int((excluded & ok).sum())
        score = fails / n_fail - (succs / n_succ if n_succ else 0.0)
        key = (score, -abs(float(t) - now))
        if score > 0 and key > best[:2]:
            best = (score, -abs(float(t) - now), float(t), fails, succs)
    if best[2] is not None:
        advice.suggested, advice.failures_excluded, advice.successes_excluded = best[2], best[3], best[4]
    return advice


def rule_outcomes(rows, bins: int = 5) -> list[RuleAdvice]:
    """Every rule the rows' cycles carry with a threshold, by name."""
    return [advise(name, seen, bins) for name, seen in sorted(observations(rows).items())]


def report_lines(advice: list[RuleAdvice]) -> list[str]:
    """The analysis in words, a rule a paragraph."""
    lines = []
    for a in advice:
        side = ">=" if a.at_least else "<="
        lines.append(f"{a.rule} (value {side} {a.threshold:g} {a.unit}): {a.cycles} cycles, {a.successes} succeeded")
        for b in a.bins:
            rate = "n/a" if b.success_rate is None else f"{100 * b.success_rate:.0f} %"
            lines.append(f"  slack {b.low:9.2f} .. {b.high:9.2f} {a.unit}: {b.cycles:4d} cycles, {rate} succeeded")
        if a.suggested is None:
            lines.append("  no tighter threshold would have excluded a larger share of the failures than of the "
                         "successes")
        else:
            kept = max(1, a.cycles - a.failures_excluded - a.successes_excluded)
            lines.append(f"  threshold {a.suggested:g} {a.unit} would have excluded {a.failures_excluded} of "
                         f"{a.failures} failures and {a.successes_excluded} of {a.successes} successes (J {a.j:.2f}; "
                         f"success rate {100 * a.successes / a.cycles:.0f} % -> "
                         f"{100 * (a.successes - a.successes_excluded) / kept:.0f} %)")
    strongest = max((a for a in advice if a.suggested is not None), key=lambda a: a.j, default=None)
    if strongest is not None:
        lines.append(f"the failures point most to {strongest.rule} (J {strongest.j:.2f}): {strongest.suggested:g} "
                     f"{strongest.unit} instead of {strongest.threshold:g}")
    return lines
