"""The station's cycle events (the run folder's ``events.jsonl`` documents) as the operator's log
reads them: one plain sentence each with its level.  No ``key=value``, no ``None``, no Python
dicts; the rig clock's ``t_s`` is left out (the log stamps the time of day).

A failure or a fault is an error, an abort a warning, an override or a decision information.
"""

from __future__ import annotations

import math

ERROR_OUTCOMES = {"failure", "fault"}


def _num(value, unit: str = "", digits: int = 0) -> str:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return str(value)
    if not math.isfinite(x):
        return "unknown"
    return f"{x:.{digits}f}{unit}"


def _point(p) -> str:
    return "(" + ", ".join(_num(v) for v in p) + ") µm"


def _outcome_level(outcome: str | None) -> str:
    return "error" if outcome in ERROR_OUTCOMES else "warning" if outcome == "aborted" else "info"


def _cause(cause) -> str:
    return f": {cause}" if cause else ""


def _override(o: dict) -> str:
    text = f"{o.get('gripper', '?')} moved by {_num(o.get('displacement_um'), ' µm')}"
    if o.get("forced"):
        text += " (forced past a rule)"
    return text


def _decision(d: dict) -> str:
    target = f"target {d['target']}" if d.get("target") is not None else "the target"
    action = d.get("action")
    overrides = d.get("overrides") or []
    if action == "reject":
        return f"The operator rejected {target}; the next one is tried."
    if overrides:
        return f"The operator overrode {target}: " + "; ".join(_override(o) for o in overrides) + "."
    return f"The operator accepted {target} as proposed."


def _grasp_points(d: dict) -> str:
    tips = {g: p for g, p in (d.get("tips_um") or {}).items() if p is not None}
    if not tips:
        return "Grasp points planned."
    return "Grasp points planned: " + "; ".join(f"{g} at {_point(p)}" for g, p in tips.items()) + "."


def _generic(d: dict) -> str:
    """An event this module does not know yet: its name and its values, in words."""
    name = str(d.get("event", "event"))
    parts = []
    for k, v in d.items():
        if k in ("event", "mode", "t_s", "cycle") or v is None or v == "" or isinstance(v, (dict, list)):
            continue
        parts.append(f"{k.replace('_', ' ')} {v}")
    return name[:1].upper() + name[1:] + (": " + ", ".join(parts) if parts else "") + "."


def sentence(d: dict) -> tuple[str, str] | None:
    """``(level, sentence)`` for one event document, or None for those the window says itself
    (the cycle's end: the window logs it with the cycle's number)."""
    event = d.get("event")
    if event == "finished":
        return None
    if event == "step":
        return "info", f"Cycle step: {str(d.get('step')).replace('_', ' ')}."
    if event == "detected":
        return "info", f"Detected {d.get('objects', 0)} objects, {d.get('graspable', 0)} of them graspable."
    if event == "skipped":
        return "info", f"Target {d.get('target')} set aside{_cause(d.get('reason'))}."
    if event == "chosen":
        return "info", f"Target {d.get('target')} chosen."
    if event == "turned":
        why = f" ({d['why']})" if d.get("why") else ""
        return "info", (f"The stage turned by {_num(d.get('angle_deg'), '°', 1)} to "
                        f"{_num(d.get('stage_deg'), '°', 1)}{why}.")
    if event == "warning":
        return "warning", f"{str(d.get('message', '')).capitalize()}."
    if event == "decision":
        return "info", _decision(d)
    if event == "predicted":
        why = d.get("why") or "the target was not graspable as re-imaged"
        return "warning", f"Target {d.get('target')}: {why}."
    if event == "grasp points":
        return "info", _grasp_points(d)
    if event == "verified":
        outcome = d.get("outcome")
        return _outcome_level(outcome), f"Verification: {outcome}{_cause(d.get('cause'))}."
    if event in ("fault", "aborted", "failure"):
        said = {"fault": "faulted", "aborted": "was aborted", "failure": "failed"}[event]
        return _outcome_level(event), f"The cycle {said}{_cause(d.get('cause'))}; the rig goes to its safe state."
    return "info", _generic(d)


def cycle_summary(number: int, result) -> tuple[str, str]:
    """The cycle's end as one sentence, at its outcome's level."""
    took = f" after {result.cycle_s:.1f} s" if result.cycle_s else ""
    return _outcome_level(result.outcome), f"Cycle {number}: {result.outcome}{took}{_cause(result.cause)}."
