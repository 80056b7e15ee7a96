"""The force tests' quantities as the Histograms tab draws them: which quantity each test kind offers, in
what unit, which tests count, and the histogram's bins.  No Qt (the widget is
:mod:`fibrobot_gui.widgets.force_histograms`).

A test is its result dict (``ForceTestResult.to_dict``: ``kind``, ``strength_role``, ``excluded``,
``peak_force_uN``, ...).  Two sorts of quantity:

- **break** quantities (peak force, stress, work to break, displacement and strain at break): a test whose
  ``strength_role`` is ``value`` counts; ``censored`` (it did not break: a slip, the pull's limit, a bond-shear
  test's fiber broke first) is a lower bound, drawn apart (stacked, another colour); ``excluded`` (a break at
  the jaw, an unclear test, every bending test) is left out, as the record's summary and the Weibull fit do;
- **stiffness** quantities (stiffness, bending stiffness EI, the bending push's peak load): every test counts
  (its loading line is measured whatever broke after).

A test the operator excluded (``excluded``: the reason) is left out of both; every test left out is counted by
why, for the plot's label.

    histogram(tests, kind, key) -> QuantityHistogram
    note(hist, *, short=False) -> str
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_BINS = 12
BY_OPERATOR = "by the operator"
# a failure mode as the label's "left out" says it
LEFT_OUT_AS = {"fiber broke at the jaw": "broke at the jaw"}


@dataclass(frozen=True)
class Quantity:
    key: str  # the result dict's
    name: str  # as the axis says it
    unit: str  # shown
    scale: float  # shown = value * scale
    breaks: bool  # a break quantity (the strength role decides) or a stiffness one (every test counts)


def _q(key, name, unit, scale=1.0, breaks=True) -> Quantity:
    return Quantity(key, name, unit, scale, breaks)


_PEAK = _q("peak_force_uN", "peak force", "mN", 1e-3)
_STIFFNESS = _q("stiffness_N_per_m", "stiffness", "N/m", breaks=False)
_WORK = _q("work_to_break_nJ", "work to break", "nJ")
_AT_BREAK = _q("displacement_at_break_um", "displacement at break", "µm")
_STRAIN = _q("strain_at_break", "strain at break", "%", 100.0)  # (a fraction in the dict)
_STRESS = _q("stress_MPa", "stress at peak", "MPa")
# in order, per kind; strain and stress only where a test has them
QUANTITIES: dict[str, tuple[Quantity, ...]] = {
    "bond-shear": (_PEAK, _STIFFNESS, _WORK, _AT_BREAK),
    "tensile": (_PEAK, _STRESS, _STRAIN, _STIFFNESS, _WORK, _AT_BREAK),
    "bending": (_q("bending_EI_Nm2", "bending stiffness EI", "10⁻¹² N·m²", 1e12, breaks=False), _STIFFNESS,
                _q("peak_force_uN", "peak load", "µN", breaks=False)),  # (a push to a deflection: no strength)
}
OPTIONAL = {"strain_at_break", "stress_MPa"}


def quantities(kind: str, tests: list[dict] = ()) -> tuple[Quantity, ...]:
    """The quantities offered for ``kind``: strain and stress only when one of its ``tests`` has them."""
    have = {k for t in tests if t.get("kind") == kind for k in OPTIONAL if t.get(k) is not None}
    return tuple(q for q in QUANTITIES.get(kind, ()) if q.key not in OPTIONAL or q.key in have)


def quantity(kind: str, key: str) -> Quantity:
    for q in QUANTITIES[kind]:
        if q.key == key:
            return q
    raise KeyError(f"{kind} tests have no quantity {key!r}")


@dataclass(frozen=True)
class QuantityHistogram:
    kind: str
    quantity: Quantity
    edges: np.ndarray  # the bins' edges in the shown unit (bins + 1; empty without a value)
    counted: np.ndarray  # per bin, the tests that count
    censored: np.ndarray  # per bin, the tests that did not break: their value the most they held (a lower bound)
    left_out: dict[str, int]  # why -> tests not drawn (the operator's exclusion, a break at the jaw, unclear)
    unbroken: int  # censored tests without this quantity (nothing broke: no work to break, no strain at break)
    no_value: int  # other tests that count without this quantity
    tests: int  # of this kind

    @property
    def n_counted(self) -> int:
        return int(self.counted.sum())

    @property
    def n_censored(self) -> int:
        return int(self.censored.sum())


def _bins(values: np.ndarray) -> np.ndarray:
    lo, hi = float(values.min()), float(values.max())
    if hi == lo:  # one value (or all equal): one bin around it
        half = abs(lo) * 0.05 or 0.5
        return np.array([lo - half, lo + half])
    n = min(MAX_BINS, int(np.ceil(np.log2(values.size))) + 1)  # Sturges
    return np.histogram_bin_edges(values, bins=n, range=(lo, hi))


def histogram(tests: list[dict], kind: str, key: str) -> QuantityHistogram:
    """The histogram of quantity ``key`` (one of :data:`QUANTITIES`' keys for ``kind``) over the ``kind``
    tests among ``tests``: which count, which are censored, which are left out and why."""
    q = quantity(kind, key)
    mine = [t for t in tests if t.get("kind") == kind]
    left_out: dict[str, int] = {}
    counted, censored = [], []
    unbroken = no_value = 0
    for t in mine:
        role = t.get("strength_role") or "excluded"
        if t.get("excluded"):
            why = BY_OPERATOR
        elif q.breaks and role == "excluded":
            mode = t.get("failure_mode") or "unclear"
            why = LEFT_OUT_AS.get(mode, mode)
        else:
            why = None
        if why is not None:
            left_out[why] = left_out.get(why, 0) + 1
            continue
        v = t.get(key)
        if v is None or not np.isfinite(float(v)):
            if q.breaks and role == "censored":
                unbroken += 1
            else:
                no_value += 1
            continue
        (censored if q.breaks and role == "censored" else counted).append(float(v) * q.scale)
    drawn = np.array(counted + censored, dtype=float)
    edges = _bins(drawn) if drawn.size else np.zeros(0)
    per_bin = [np.histogram(v, bins=edges)[0] if drawn.size else np.zeros(0, dtype=int) for v in (counted, censored)]
    return QuantityHistogram(kind, q, edges, *per_bin, left_out, unbroken, no_value, len(mine))


def axis_label(q: Quantity) -> str:
    return f"{q.name} ({q.unit})"


def note(h: QuantityHistogram, *, short: bool = False) -> str:
    """What the histogram counts, in words: ``"5 broke; 2 did not break (orange); left out: 1 broke at the jaw,
    1 by the operator"``; ``short``: ``"5 broke, 2 did not (orange); 2 left out"`` (a narrow dock)."""
    if not h.tests:
        return f"no {h.kind} test yet"
    if h.quantity.breaks:
        text = f"{h.n_counted} broke"
        if short and h.n_censored + h.unbroken:
            text += f", {h.n_censored + h.unbroken} did not" + (" (orange)" if h.n_censored else "")
        if h.n_censored and not short:
            text += f"; {h.n_censored} did not break (orange)"
        if h.unbroken and not short:
            text += f"; {h.unbroken} did not break (no {h.quantity.name})"
    else:
        text = f"{h.n_counted} test{'s' if h.n_counted != 1 else ''}"
    if h.no_value and not short:
        text += f"; {h.no_value} without a value"
    n_out = sum(h.left_out.values())
    if n_out and short:
        text += f"; {n_out} left out"
    elif n_out:
        text += "; left out: " + ", ".join(f"{n} {why}" for why, n in sorted(h.left_out.items()))
    return text
