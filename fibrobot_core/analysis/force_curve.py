"""One force–displacement curve of a test (bond shear, fiber tensile, bending): what it measured and how it ended.

:func:`analyze_curve` takes the moving jaw's displacement, the sensor's force and the time of each
sample and returns a :class:`CurveResult`: the peak, the loading stiffness, the break (its displacement,
the work to it), the sensor's baseline and drift, and the curve's shape class (``broke``, ``slipped``,
``no-break``, ``unclear``) with a sentence saying why.  What broke (the bond, the fiber, the fiber at
the jaw) the curve cannot tell: :func:`failure_mode` combines the shape with what the images taken
after the test show (:class:`Reimaging`), and :func:`strength_role` says whether the test's peak is a
strength value, a lower bound (right-censored: :func:`~fibrobot_core.analysis.strength_stats.weibull_fit`)
or excluded from the strength statistics.

Units: force µN, displacement µm, time s; 1 µN/µm = 1 N/m; 1 µN·µm = 1e-12 J = 1e-3 nJ;
1 µN/µm² = 1 MPa.  Tension is positive.  docs/measurements.md gives the formulas and rules.

Public API::

    analyze_curve(displacement_um, force_uN, t_s, kind, *, params=DEFAULT_CURVE,
                  system_compliance_um_per_uN=None) -> CurveResult
    failure_mode(curve, kind, reimaged, *, params=DEFAULT_CURVE) -> (mode, why)
    strength_role(mode, kind) -> "value" | "censored" | "excluded"
    excluded_from_strength(mode, kind="tensile") -> bool
    bending_stiffness(force_uN, deflection_um, span_um, model="clamped") -> EI in N·m²
    strain_at_break(curve, free_length_um) -> float | None
    stress_MPa(force_uN, width_um, model="ribbon", *, params=DEFAULT_CURVE) -> MPa
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

from fibrobot_core.errors import BadInputError, ParameterError
from fibrobot_core.params import param

KINDS = ("bond-shear", "tensile", "bending")
SHAPES = ("broke", "slipped", "no-break", "unclear")
MODES = ("bond broke", "fiber broke", "fiber broke at the jaw", "jaw slipped", "nothing broke within the limit",
         "unclear")
MIN_POINTS = 5
REST_SPEED_SHARE = 0.1  # the jaw at rest: slower than this share of the pull's speed
NJ_PER_UN_UM = 1e-3  # 1 µN·µm = 1e-12 J = 1e-3 nJ

#: beam models of a bending test: F = C·EI·δ/L³ (point load; C by the supports)
BEAM_FACTORS = {"clamped": 192.0, "simply-supported": 48.0, "cantilever": 3.0}


@dataclass(frozen=True)
class CurveParams:
    """How a force curve is read: what counts as a break, a slip, the loading region, nothing at all."""

    break_remaining_share: float = param(0.3, unit="", min=0.0, max=0.95,
                                         doc="a break: the force falls below this share of the load just before "
                                             "(0.3: a drop of 70 %) within break_window_um")
    break_window_um: float = param(2.0, unit="µm", min=0.001, max=100.0,
                                   doc="the stage travel within which a break's drop happens")
    break_min_share_of_peak: float = param(0.5, unit="", min=0.0, max=1.0,
                                           doc="a break drops from a load of at least this share of the peak "
                                               "(smaller drops early on are noise or settling)")
    fit_low_share: float = param(0.1, unit="", min=0.0, max=0.9,
                                 doc="the loading region fitted for stiffness starts at this share of the peak")
    fit_high_share: float = param(0.5, unit="", min=0.05, max=1.0,
                                  doc="the loading region fitted for stiffness ends at this share of the peak")
    noise_floor_uN: float = param(10.0, unit="µN", min=0.0, max=1e6,
                                  doc="a peak below this (or below noise_sigmas of the pre-load noise) is nothing")
    noise_sigmas: float = param(6.0, unit="", min=0.0, max=100.0,
                                doc="a peak below this many standard deviations of the pre-load noise is nothing")
    rest_tolerance_um: float = param(0.02, unit="µm", min=0.0, max=10.0,
                                     doc="the pre-load segment: the leading samples within this of the first "
                                         "displacement (the jaw not yet moving)")
    min_preload_points: int = param(5, unit="", min=3, max=100000,
                                    doc="fewer samples at rest than this: no baseline or drift is estimated")
    backstep_tolerance_um: float = param(0.05, unit="µm", min=0.0, max=10.0,
                                         doc="the displacement may step back this much (encoder jitter); more is "
                                             "a reversal, refused")
    plateau_share: float = param(0.9, unit="", min=0.5, max=0.99,
                                 doc="the force is at its plateau from where it first reaches this share of the peak")
    slip_min_travel_um: float = param(5.0, unit="µm", min=0.0, max=1e5,
                                      doc="a slip: the force held its plateau over at least this much further travel")
    slip_min_travel_share: float = param(0.5, unit="", min=0.0, max=100.0,
                                         doc="... and over at least this share of the travel it took to load it")
    slip_drop_share: float = param(0.1, unit="", min=0.01, max=0.9,
                                   doc="a stick-slip event: a drop of at least this share of the peak")
    jaw_break_distance_um: float = param(50.0, unit="µm", min=0.0, max=5000.0,
                                         doc="a fiber break within this distance of a jaw is a break at the jaw")
    ribbon_thickness_ratio: float = param(0.2, unit="", min=0.01, max=1.0,
                                          doc="the collapsed fiber's thickness over its width (the cross-section "
                                              "of stress_MPa: width × ratio·width)")

    def check(self) -> None:
        if self.fit_low_share >= self.fit_high_share:
            raise ParameterError(f"fit_low_share ({self.fit_low_share:g}) must be below fit_high_share "
                                 f"({self.fit_high_share:g}): the loading region would be empty")


DEFAULT_CURVE = CurveParams()


@dataclass(frozen=True)
class CurveResult:
    """What one curve measured.  Displacements are the corrected ones (less the sensor's compliance when given);
    forces are less the baseline and its drift when a pre-load segment gave them."""

    kind: str
    peak_force_uN: float
    displacement_at_peak_um: float
    stiffness_N_per_m: float | None  # slope of the loading region (µN/µm = N/m); None: too few samples in it
    onset_um: float | None  # where the loading line crosses zero force (toe-compensated zero of strain)
    displacement_at_break_um: float | None
    work_to_break_nJ: float | None  # ∫F dx from the first sample to the break
    baseline_uN: float | None  # the sensor's reading at the pull's start (from the pre-load segment)
    drift_uN_per_s: float | None
    noise_uN: float | None  # standard deviation of the pre-load segment about its line
    failure_mode: str  # one of SHAPES
    why: str
    break_index: int | None
    slip_events: int  # stick-slip drops on the plateau (each ≥ slip_drop_share of the peak)
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Reimaging:
    """What the images taken after the test show (None: not seen).  In a bond test the fibers between the jaws
    are the primary and the secondary fiber."""

    fiber_continuous_between_jaws: bool | None = None
    break_distance_from_jaw_um: float | None = None  # the fiber's break, from the nearer jaw
    bond_separated: bool | None = None


def _vector(name: str, values) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise BadInputError(f"{name} is not an array of numbers ({exc}): pass one number per sample") from None
    if a.ndim != 1:
        raise BadInputError(f"{name} has shape {a.shape}: pass a one-dimensional array, one value per sample")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise BadInputError(f"{name} has {bad.size} NaN or infinite value(s), the first at sample {bad[0]}: "
                            "drop or interpolate those samples before the analysis")
    return a


def _check_inputs(displacement_um, force_uN, t_s, kind: str, params: CurveParams):
    if kind not in KINDS:
        raise BadInputError(f"kind {kind!r} is not a test kind: use one of {', '.join(KINDS)}")
    x, f, t = _vector("displacement_um", displacement_um), _vector("force_uN", force_uN), _vector("t_s", t_s)
    if not (x.size == f.size == t.size):
        raise BadInputError(f"displacement_um, force_uN and t_s have {x.size}, {f.size} and {t.size} samples: "
                            "pass the three arrays of the same record, one value each per sample")
    if x.size < MIN_POINTS:
        raise BadInputError(f"the curve has {x.size} sample(s), at least {MIN_POINTS} are needed: "
                            "record the test at a higher rate or check the record is complete")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise BadInputError(f"t_s does not increase at sample {k + 1} ({t[k]:g} s then {t[k + 1]:g} s): "
                            "pass the samples in the order they were taken, each with its own time")
    back = np.maximum.accumulate(x) - x
    if np.any(back > params.backstep_tolerance_um):
        k = int(np.flatnonzero(back > params.backstep_tolerance_um)[0])
        raise BadInputError(f"displacement_um goes back by {back[k]:.3g} µm at sample {k} (t = {t[k]:g} s): "
                            "this analysis takes one monotonic pull; split the record at the reversal")
    return x, f, t


def _range_max(values: np.ndarray, start: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """max(values[start[i] : stop[i] + 1]) for every i (a sparse table: no loop over samples)."""
    table = [values]
    while (1 << len(table)) <= values.size:
        prev, half = table[-1], 1 << (len(table) - 1)
        table.append(np.maximum(prev[:-half], prev[half:]))
    length = stop - start + 1
    level = np.floor(np.log2(length)).astype(int)
    out = np.empty(start.size)
    for k in np.unique(level):  # one pass per power of two, not per sample
        sel = level == k
        row = table[k]
        out[sel] = np.maximum(row[start[sel]], row[stop[sel] - (1 << k) + 1])
    return out


def _preload(x: np.ndarray, f: np.ndarray, t: np.ndarray, params: CurveParams):
    """Baseline at the pull's start, drift and noise from the leading samples at rest (None each without them).

    At rest: within ``rest_tolerance_um`` of the first displacement, and moving at less than a tenth of the
    pull's speed (a pull sampled finely enough stays within the tolerance for a few samples, and is not a rest).
    """
    moving = np.flatnonzero(np.abs(x - x[0]) > params.rest_tolerance_um)
    n_rest = int(moving[0]) if moving.size else x.size
    if n_rest < params.min_preload_points or n_rest == x.size:
        return None, None, None, n_rest
    tr, fr = t[:n_rest] - t[n_rest - 1], f[:n_rest]
    pull_speed = (x[-1] - x[n_rest - 1]) / (t[-1] - t[n_rest - 1])
    if abs(np.polyfit(tr, x[:n_rest], 1)[0]) >= REST_SPEED_SHARE * pull_speed:
        return None, None, None, n_rest
    drift, intercept = np.polyfit(tr, fr, 1)
    noise = float(np.std(fr - (intercept + drift * tr), ddof=2))
    return float(intercept), float(drift), noise, n_rest


def analyze_curve(displacement_um, force_uN, t_s, kind: str, *, params: CurveParams = DEFAULT_CURVE,
                  system_compliance_um_per_uN: float | None = None) -> CurveResult:
    """Read one pull: peak, stiffness, break, work, baseline and drift, and the curve's shape class.

    The force is corrected first: less the pre-load segment's line (baseline + drift·(t - t_start)) when the
    record begins with at least ``min_preload_points`` samples at rest.  Then the displacement: less
    force·compliance when ``system_compliance_um_per_uN`` is given (the sensor's and gripper's own give).
    Drops are judged on the stage's displacement as given (a break's sudden unloading moves the corrected
    one by compliance·drop), everything else on the corrected one.
    """
    params.check()
    x_stage, f_raw, t = _check_inputs(displacement_um, force_uN, t_s, kind, params)
    notes: list[str] = []
    baseline, drift, noise, n_rest = _preload(x_stage, f_raw, t, params)
    if baseline is None:
        f = f_raw
        notes.append(f"no pre-load segment (at least {params.min_preload_points} samples with the jaw at rest): "
                     "the force is taken as tared, its drift not corrected")
    else:
        f = f_raw - (baseline + drift * (t - t[n_rest - 1]))
    if system_compliance_um_per_uN is not None:
        if not np.isfinite(system_compliance_um_per_uN) or system_compliance_um_per_uN < 0:
            raise BadInputError(f"system_compliance_um_per_uN = {system_compliance_um_per_uN!r}: pass a finite "
                                "compliance ≥ 0 µm/µN (the sensor's and gripper's deflection per µN), or None")
        x = x_stage - f * system_compliance_um_per_uN
    else:
        x = x_stage

    i_peak = int(np.argmax(f))
    peak = float(f[i_peak])
    threshold = max(params.noise_floor_uN, params.noise_sigmas * noise if noise is not None else 0.0)
    common = dict(kind=kind, peak_force_uN=peak, displacement_at_peak_um=float(x[i_peak]), baseline_uN=baseline,
                  drift_uN_per_s=drift, noise_uN=noise)
    if peak < threshold:
        why = (f"the force never rose above the noise ({peak:.3g} µN at most, {threshold:.3g} µN needed): "
               "nothing was loaded; check the grasp")
        if -float(f.min()) >= threshold:
            why += f" and the sensor's sign (the force reached {float(f.min()):.3g} µN: tension is positive)"
        return CurveResult(**common, stiffness_N_per_m=None, onset_um=None, displacement_at_break_um=None,
                           work_to_break_nJ=None, failure_mode="unclear", why=why, break_index=None, slip_events=0,
                           notes=tuple(notes))

    # the loading region: the first rise from fit_low_share to fit_high_share of the peak
    stiffness = onset = None
    i_high = int(np.argmax(f >= params.fit_high_share * peak))
    below = np.flatnonzero(f[: i_high + 1] <= params.fit_low_share * peak)
    i_low = int(below[-1]) if below.size else 0
    if i_high - i_low + 1 >= 3 and np.ptp(x[i_low: i_high + 1]) > 0:
        stiffness, intercept = (float(v) for v in np.polyfit(x[i_low: i_high + 1], f[i_low: i_high + 1], 1))
        onset = -intercept / stiffness if stiffness > 0 else None
    else:
        notes.append(f"{i_high - i_low + 1} sample(s) between {params.fit_low_share:.0%} and "
                     f"{params.fit_high_share:.0%} of the peak: too few to fit the stiffness; sample faster "
                     "or pull slower")

    # a break: the first sample below break_remaining_share of the most in the break_window_um behind it
    start = np.searchsorted(x_stage, x_stage - params.break_window_um, side="left")
    start = np.minimum(start, np.arange(x_stage.size))  # (a jitter step back keeps the window non-empty)
    behind = _range_max(f, start, np.arange(x_stage.size))
    dropped = (f < params.break_remaining_share * behind) & (behind >= max(threshold, params.break_min_share_of_peak
                                                                            * peak))
    if dropped.any():
        j = int(np.argmax(dropped))
        i_break = int(start[j] + np.argmax(f[start[j]: j + 1]))
        work = float(np.sum(0.5 * (f[1: i_break + 1] + f[:i_break]) * np.diff(x[: i_break + 1]))) * NJ_PER_UN_UM
        fb = float(f[i_break])
        why = (f"the force fell from {fb:.4g} µN to {float(f[j]):.3g} µN ({1 - float(f[j]) / fb:.0%}) within "
               f"{float(x_stage[j] - x_stage[i_break]):.3g} µm of travel: a sharp drop of most of the load")
        return CurveResult(**common, stiffness_N_per_m=stiffness, onset_um=onset,
                           displacement_at_break_um=float(x[i_break]), work_to_break_nJ=work, failure_mode="broke",
                           why=why, break_index=i_break, slip_events=0, notes=tuple(notes))

    # no break: a plateau held over further travel (slip), or a pull that ended still loading
    i_plateau = int(np.argmax(f >= params.plateau_share * peak))
    travel = float(x[-1] - x[i_plateau])
    loading = float(x[i_plateau] - (x[0] if onset is None else onset))
    peaks, _ = find_peaks(f[i_plateau:], prominence=params.slip_drop_share * peak)
    slips = int(peaks.size)
    end = float(np.median(f[-min(MIN_POINTS, f.size):]))
    held = travel >= max(params.slip_min_travel_um, params.slip_min_travel_share * max(loading, 0.0))
    if held and end >= params.break_remaining_share * peak:
        form = f"a stick-slip sawtooth of {slips} drop(s)" if slips else "a plateau"
        shape = "slipped"
        why = (f"the force stopped rising at {peak:.4g} µN and held {form} over {travel:.3g} µm of further travel "
               f"(it took {loading:.3g} µm to load), without a sharp drop")
    elif held:
        shape = "unclear"
        why = (f"the force fell gradually to {end:.3g} µN ({end / peak:.0%} of its {peak:.4g} µN peak) over "
               f"{travel:.3g} µm, without a sharp drop: neither a break nor a held plateau; re-image")
    else:
        shape = "no-break"
        why = (f"the pull ended at {float(x[-1]):.4g} µm with the force at {end:.4g} µN "
               f"({end / peak:.0%} of its peak), still loading: nothing broke within the displacement limit")
    return CurveResult(**common, stiffness_N_per_m=stiffness, onset_um=onset, displacement_at_break_um=None,
                       work_to_break_nJ=None, failure_mode=shape, why=why, break_index=None, slip_events=slips,
                       notes=tuple(notes))


def _fiber_break(reimaged: Reimaging, params: CurveParams, what: str) -> tuple[str, str]:
    d = reimaged.break_distance_from_jaw_um
    if d is None:
        return "unclear", (f"{what}, but not where: measure the break's distance from the nearer jaw "
                           f"(within {params.jaw_break_distance_um:g} µm it is a break at the jaw)")
    if d <= params.jaw_break_distance_um:
        return "fiber broke at the jaw", (f"{what} {d:g} µm from a jaw (within {params.jaw_break_distance_um:g} µm): "
                                          "the jaw's grip, not the fiber, set the load")
    return "fiber broke", f"{what} {d:g} µm from the nearer jaw (more than {params.jaw_break_distance_um:g} µm)"


def failure_mode(curve: CurveResult, kind: str, reimaged: Reimaging | None, *,
                 params: CurveParams = DEFAULT_CURVE) -> tuple[str, str]:
    """The test's failure mode (one of :data:`MODES`) and why, from the curve's shape and the images after it.

    - ``unclear`` curve: ``unclear``.
    - ``no-break``: ``nothing broke within the limit``; ``slipped``: ``jaw slipped`` -- unless the images show a
      broken fiber or a separated bond, which the curve does not: ``unclear`` (the evidence disagrees).
    - ``broke``: what broke needs the images (without them ``unclear``).  A fiber not continuous between the jaws
      broke: ``fiber broke at the jaw`` within ``jaw_break_distance_um`` of a jaw, else ``fiber broke``; in a bond
      test with the fibers whole and the bond separated, ``bond broke``; everything whole and the bond (if any)
      holding: the fiber was pulled out of a jaw, ``jaw slipped``.
    """
    if kind not in KINDS:
        raise BadInputError(f"kind {kind!r} is not a test kind: use one of {', '.join(KINDS)}")
    r = reimaged or Reimaging()
    fiber_broken = r.fiber_continuous_between_jaws is False
    bond_apart = kind == "bond-shear" and r.bond_separated is True
    if curve.failure_mode == "unclear":
        return "unclear", curve.why
    if curve.failure_mode in ("no-break", "slipped"):
        mode = "nothing broke within the limit" if curve.failure_mode == "no-break" else "jaw slipped"
        if fiber_broken or bond_apart:
            seen = "a broken fiber" if fiber_broken else "the bond separated"
            return "unclear", (f"the curve shows no sharp drop ({curve.why}) but the images show {seen}: "
                               "check the record and the images")
        return mode, curve.why
    if reimaged is None:
        return "unclear", (f"the curve broke at {curve.peak_force_uN:.4g} µN but what broke needs the images "
                           "after the break: re-image the fiber and the jaws")
    if fiber_broken:
        return _fiber_break(r, params, "the fiber broke")
    if kind == "bond-shear" and r.bond_separated is True:
        if r.fiber_continuous_between_jaws is None:
            return "unclear", "the bond separated, but whether a fiber broke too is not seen: re-image the fibers"
        return "bond broke", "the bond separated with the fibers whole: the sharp drop was the bond"
    if r.fiber_continuous_between_jaws is True and (kind != "bond-shear" or r.bond_separated is False):
        return "jaw slipped", ("the load dropped sharply but the fiber is whole" +
                               (" and the bond holds" if kind == "bond-shear" else "") +
                               ": the fiber was pulled out of a jaw")
    return "unclear", "the curve broke but the images do not show what: re-image the fiber, the bond and the jaws"


def strength_role(mode: str, kind: str) -> str:
    """What a test's peak force is to the strength statistics: ``value`` (a strength), ``censored`` (a lower bound:
    the specimen held at least that load) or ``excluded``.

    Tensile: a fiber break away from the jaws is a value; a slip or a pull to the limit is censored; a break at the
    jaw is excluded (the jaw's damage, not the fiber, set it: the standard practice).  Bond shear: the bond
    breaking is a value; any fiber break, slip or pull to the limit is censored (the bond held that much).
    Bending tests measure stiffness, not strength: excluded.  ``unclear`` is excluded everywhere.
    """
    if mode not in MODES:
        raise BadInputError(f"failure mode {mode!r} is not one of {', '.join(MODES)}")
    if kind not in KINDS:
        raise BadInputError(f"kind {kind!r} is not a test kind: use one of {', '.join(KINDS)}")
    if kind == "bending" or mode == "unclear":
        return "excluded"
    if kind == "bond-shear":
        return "value" if mode == "bond broke" else "censored"
    return {"fiber broke": "value", "jaw slipped": "censored",
            "nothing broke within the limit": "censored"}.get(mode, "excluded")


def excluded_from_strength(mode: str, kind: str = "tensile") -> bool:
    """True when the test is left out of the strength statistics (a break at the jaw, an unclear test)."""
    return strength_role(mode, kind) == "excluded"


def _positive(name: str, value) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise BadInputError(f"{name} = {value!r}: pass finite values > 0")
    return a


def bending_stiffness(force_uN, deflection_um, span_um: float, model: str = "clamped") -> float:
    """The fiber's bending stiffness EI [N·m²] from a point load at the middle of the span (at the free end for
    ``cantilever``).

    Small-deflection Euler–Bernoulli beam: F = C·EI·δ/L³, so EI = F·L³/(C·δ), with C = 192 for a beam clamped at
    both ends (``clamped``: the fiber held in two grippers), 48 simply supported (``simply-supported``: resting on
    two edges), 3 for a cantilever loaded at its end.  With arrays of force and deflection F/δ is their
    least-squares slope through the origin.  Units: µN·µm³/µm = 1e-18 N·m².
    """
    if model not in BEAM_FACTORS:
        raise BadInputError(f"beam model {model!r}: use one of {', '.join(BEAM_FACTORS)}")
    f = np.asarray(force_uN, dtype=float)
    d = _positive("deflection_um", deflection_um)
    if f.shape != d.shape or not np.all(np.isfinite(f)):
        raise BadInputError(f"force_uN has shape {f.shape} and deflection_um {d.shape}: pass finite forces, "
                            "one per deflection")
    length = float(_positive("span_um", span_um))
    slope_uN_per_um = float(np.sum(f * d) / np.sum(d * d))
    return slope_uN_per_um * length**3 / BEAM_FACTORS[model] * 1e-18


def strain_at_break(curve: CurveResult, free_length_um: float) -> float | None:
    """The fiber's strain at break (a fraction, not %): (x_break − x_onset)/L0, with L0 the free length between
    the jaws at the pull's start and x_onset where the loading line crosses zero force (the slack taken up).
    None when the curve did not break."""
    length = float(_positive("free_length_um", free_length_um))
    if curve.displacement_at_break_um is None:
        return None
    if curve.onset_um is None:
        raise BadInputError("the curve has no fitted loading region, so no onset to measure the strain from: "
                            "record the loading at a higher rate")
    return (curve.displacement_at_break_um - curve.onset_um) / length


def stress_MPa(force_uN, width_um, model: str = "ribbon", *, params: CurveParams = DEFAULT_CURVE):
    """The tensile stress [MPa] over the cross-section estimated from the fiber's measured width.

    ``ribbon``: a dry fiber collapsed flat (lumen closed) is a ribbon of its imaged width w and thickness
    ratio·w (``ribbon_thickness_ratio``, 0.2 by default: a 30 µm wide fiber of 3 µm walls), so A = ratio·w²
    and σ = F/A; 1 µN/µm² = 1 MPa.  The cross-section is an assumption: state the ratio with the results.
    """
    if model != "ribbon":
        raise BadInputError(f"cross-section model {model!r}: only 'ribbon' (a collapsed fiber) is implemented")
    f = np.asarray(force_uN, dtype=float)
    w = _positive("width_um", width_um)
    stress = f / (params.ribbon_thickness_ratio * w * w)
    return float(stress) if stress.ndim == 0 else stress
