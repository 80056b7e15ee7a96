"""A run's strength distributions: the summary and its bootstrap intervals, and the censored Weibull fit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from fibrobot_core.analysis.strength_stats import DEFAULT_STATS, summary, weibull_fit
from fibrobot_core.errors import BadInputError


def test_the_summary_of_known_values():
    s = summary([1.0, 2.0, 3.0, 4.0, 10.0])
    assert (s.count, s.mean, s.median) == (5, 4.0, 3.0)
    assert s.std == pytest.approx(np.sqrt(50.0 / 4))
    assert s.mean_ci[0] < s.mean < s.mean_ci[1] and s.median_ci[0] <= s.median <= s.median_ci[1]
    assert 1.0 <= s.mean_ci[0] and s.mean_ci[1] <= 10.0 and s.confidence == 0.95


def test_the_bootstrap_is_seeded_and_its_interval_covers_like_the_normal_one():
    rng = np.random.default_rng(5)
    values = rng.normal(5000.0, 800.0, 200)  # bond strengths in µN
    s = summary(values)
    assert summary(values) == s  # the same numbers each time
    half = 1.96 * values.std(ddof=1) / np.sqrt(values.size)  # the normal interval, ±110 µN
    assert s.mean_ci[0] == pytest.approx(values.mean() - half, abs=0.15 * half)
    assert s.mean_ci[1] == pytest.approx(values.mean() + half, abs=0.15 * half)
    other = summary(values, params=dataclasses.replace(DEFAULT_STATS, seed=1))
    assert other.mean_ci != s.mean_ci


def test_one_value_has_no_spread_and_bad_values_are_refused():
    s = summary([7.0])
    assert (s.count, s.mean, s.std, s.mean_ci) == (1, 7.0, None, None)
    with pytest.raises(BadInputError, match="NaN"):
        summary([1.0, np.nan, 3.0])
    with pytest.raises(BadInputError, match="at least one"):
        summary([])


def test_the_weibull_fit_agrees_with_scipy_on_uncensored_strengths():
    strengths = stats.weibull_min.rvs(5.0, scale=120.0, size=60, random_state=np.random.default_rng(6))
    shape, _, scale = stats.weibull_min.fit(strengths, floc=0)
    fit = weibull_fit(strengths)
    assert fit.shape == pytest.approx(shape, rel=0.01) and fit.scale == pytest.approx(scale, rel=0.01)
    assert fit.log_likelihood == pytest.approx(stats.weibull_min.logpdf(strengths, shape, 0, scale).sum(), abs=0.01)
    assert (fit.n, fit.n_censored) == (60, 0)


def test_censoring_the_tests_that_did_not_break_recovers_the_known_weibull_and_moves_the_scale_up():
    m, sigma0, n = 4.0, 150.0, 400  # mN; the jaws hold at most 150 mN: exp(-1), 37 % of the tests slip
    true = stats.weibull_min.rvs(m, scale=sigma0, size=n, random_state=np.random.default_rng(7))
    held = 150.0
    censored = true > held
    observed = np.minimum(true, held)
    assert 0.3 < censored.mean() < 0.44
    fit = weibull_fit(observed, censored)
    assert fit.n_censored == int(censored.sum())
    assert fit.shape == pytest.approx(m, rel=0.12) and fit.scale == pytest.approx(sigma0, rel=0.04)
    as_breaks = weibull_fit(observed)  # the slips counted as breaks at the force they reached
    only_breaks = weibull_fit(observed[~censored])  # the slips dropped
    assert fit.scale > as_breaks.scale + 5 and fit.scale > only_breaks.scale + 20
    assert abs(as_breaks.scale - sigma0) > abs(fit.scale - sigma0)


def test_the_fit_is_the_maximum_of_the_censored_likelihood():
    rng = np.random.default_rng(8)
    x = stats.weibull_min.rvs(3.0, scale=10.0, size=50, random_state=rng)
    cens = x > 12.0
    x = np.minimum(x, 12.0)
    fit = weibull_fit(x, cens)

    def ll(shape, scale):
        return (stats.weibull_min.logpdf(x[~cens], shape, 0, scale).sum()
                + stats.weibull_min.logsf(x[cens], shape, 0, scale).sum())

    assert fit.log_likelihood == pytest.approx(ll(fit.shape, fit.scale), abs=1e-6)
    for d_shape, d_scale in ((0.05, 0), (-0.05, 0), (0, 0.1), (0, -0.1)):
        assert ll(fit.shape + d_shape, fit.scale + d_scale) < fit.log_likelihood


def test_the_weibull_fit_refuses_too_few_breaks_and_bad_flags():
    with pytest.raises(BadInputError, match="2 test.s. broke .and 3 did not.*at least 3"):
        weibull_fit([1.0, 2.0, 3.0, 3.0, 3.0], [False, False, True, True, True])
    with pytest.raises(BadInputError, match="one True/False per"):
        weibull_fit([1.0, 2.0, 3.0], [0, 0, 1])
    with pytest.raises(BadInputError, match="≤ 0"):
        weibull_fit([1.0, 2.0, 0.0, 4.0])
    with pytest.raises(BadInputError, match="no spread"):
        weibull_fit([5.0, 5.0, 5.0])
