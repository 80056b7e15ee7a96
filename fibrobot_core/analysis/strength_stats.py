"""A run's strengths as distributions: a summary with bootstrap confidence intervals, and a Weibull fit that
counts the tests that did not break.

A test that slipped or reached its displacement limit did not break: its specimen held at least the peak force
it reached, a right-censored value (:func:`~fibrobot_core.analysis.force_curve.strength_role`).  Dropping such
tests biases the strength low (the strongest specimens are the ones that do not break); :func:`weibull_fit`
counts them through the survival function.

Public API::

    summary(values, *, params=DEFAULT_STATS) -> Summary
    weibull_fit(strengths, censored=None) -> WeibullFit
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from fibrobot_core.errors import BadInputError
from fibrobot_core.params import param


@dataclass(frozen=True)
class StatsParams:
    """How a run's distributions are summarised."""

    n_boot: int = param(2000, unit="", min=100, max=100000, doc="bootstrap resamples of the confidence intervals")
    confidence: float = param(0.95, unit="", min=0.5, max=0.999, doc="the confidence intervals' level")
    seed: int = param(0, unit="", min=0, max=2**32 - 1, doc="the bootstrap's random seed (the same numbers each time)")


DEFAULT_STATS = StatsParams()


@dataclass(frozen=True)
class Summary:
    count: int
    mean: float
    median: float
    std: float | None  # sample standard deviation (n - 1); None for one value
    mean_ci: tuple[float, float] | None  # percentile bootstrap interval at params.confidence; None for one value
    median_ci: tuple[float, float] | None
    confidence: float


@dataclass(frozen=True)
class WeibullFit:
    """F(x) = 1 - exp(-(x/scale)^shape): ``shape`` is the Weibull modulus m, ``scale`` σ0 (the 63.2 % strength),
    in the unit of the strengths given."""

    shape: float
    scale: float
    log_likelihood: float
    n: int
    n_censored: int


def _values(name: str, values) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise BadInputError(f"{name} is not an array of numbers ({exc}): pass one number per test") from None
    if a.ndim != 1 or a.size == 0:
        raise BadInputError(f"{name} has shape {a.shape}: pass a one-dimensional array of at least one value")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise BadInputError(f"{name} has {bad.size} NaN or infinite value(s), the first at test {bad[0]}: "
                            "leave out the tests without a value")
    return a


def summary(values, *, params: StatsParams = DEFAULT_STATS) -> Summary:
    """Count, mean, median, standard deviation and percentile-bootstrap confidence intervals of the mean and the
    median (``n_boot`` resamples with replacement, a seeded generator: the same intervals each time)."""
    x = _values("values", values)
    n = x.size
    if n == 1:
        v = float(x[0])
        return Summary(1, v, v, None, None, None, params.confidence)
    rng = np.random.default_rng(params.seed)
    resampled = x[rng.integers(0, n, size=(params.n_boot, n))]
    tail = 100 * (1 - params.confidence) / 2
    means = np.percentile(resampled.mean(axis=1), [tail, 100 - tail])
    medians = np.percentile(np.median(resampled, axis=1), [tail, 100 - tail])
    return Summary(n, float(x.mean()), float(np.median(x)), float(x.std(ddof=1)),
                   (float(means[0]), float(means[1])), (float(medians[0]), float(medians[1])), params.confidence)


def _negative_log_likelihood(theta: np.ndarray, x: np.ndarray, broke: np.ndarray):
    """−ℓ and its gradient in θ = (log m, log σ0) for x already divided by their geometric mean.

    ℓ = Σ_broke log f(x) + Σ_censored log S(x), log f = log m − log σ0 + (m − 1)·log(x/σ0) − (x/σ0)^m,
    log S = −(x/σ0)^m.
    """
    m, log_s = np.exp(theta[0]), theta[1]
    u = np.log(x) - log_s
    z = np.exp(m * u)
    r = broke.sum()
    ll = r * (theta[0] - log_s) + (m - 1) * u[broke].sum() - z.sum()
    d_log_m = r + m * u[broke].sum() - m * (z * u).sum()
    d_log_s = -r * m + m * z.sum()
    return -ll, -np.array([d_log_m, d_log_s])


def weibull_fit(strengths, censored=None) -> WeibullFit:
    """Two-parameter Weibull by maximum likelihood; ``censored[i]`` True: test i did not break and
    ``strengths[i]`` is the most it held (right-censored).

    Maximised over the logarithms of m and σ0 (both stay positive) with an exact gradient, on the strengths
    divided by their geometric mean (the fit is scale-free); at least 3 tests that broke are needed.
    """
    x = _values("strengths", strengths)
    if np.any(x <= 0):
        raise BadInputError(f"strengths has {int(np.sum(x <= 0))} value(s) ≤ 0: Weibull strengths are positive; "
                            "leave out the tests that measured nothing")
    if censored is None:
        cens = np.zeros(x.size, dtype=bool)
    else:
        cens = np.asarray(censored)
        if cens.shape != x.shape or cens.dtype != bool:
            raise BadInputError(f"censored has shape {cens.shape} and dtype {cens.dtype}: pass one True/False per "
                                f"strength ({x.size}), True for a test that did not break")
    broke = ~cens
    r = int(broke.sum())
    if r < 3:
        raise BadInputError(f"{r} test(s) broke (and {int(cens.sum())} did not): a Weibull fit needs at least 3 "
                            "that broke; test more specimens")
    if np.ptp(x[broke]) == 0 and not cens.any():
        raise BadInputError(f"all {r} strengths are {x[0]:g}: no spread to fit a Weibull modulus to")
    unit = float(np.exp(np.log(x).mean()))
    xs = x / unit
    spread = np.log(xs[broke]).std()
    m0 = np.pi / (np.sqrt(6.0) * spread) if spread > 0 else 10.0  # std of log x is π/(m√6)
    start = np.array([np.log(m0), np.log(np.mean(xs ** m0) ** (1 / m0) * (x.size / r) ** (1 / m0))])
    res = minimize(_negative_log_likelihood, start, args=(xs, broke), jac=True, method="BFGS",
                   options={"gtol": 1e-10, "maxiter": 500})
    if not np.all(np.isfinite(res.x)):
        raise BadInputError(f"the Weibull fit did not converge ({res.message}): check the strengths")
    m, scale = float(np.exp(res.x[0])), float(np.exp(res.x[1]) * unit)
    log_likelihood = -float(res.fun) - r * np.log(unit)  # back in the strengths' own unit (the density's Jacobian)
    return WeibullFit(m, scale, float(log_likelihood), int(x.size), int(cens.sum()))
