"""Statistics over seeds: what the report's tables print.

Every interval is a 95% percentile bootstrap over seeds (2,000 resamples, fixed RNG seed, so a
table is the same every time it is drawn). Comparisons against a reference algorithm resample
the seeds of each algorithm independently, as rliable's stratified bootstrap does for one task.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

RESAMPLES = 2000
LEVEL = 0.95


def bootstrap_ci(values: np.ndarray, n: int = RESAMPLES, seed: int = 0, level: float = LEVEL) -> tuple:
    """Percentile bootstrap CI of the mean over axis 0 (seeds). Returns (low, high) arrays."""
    values = np.asarray(values, dtype=float)
    if values.shape[0] < 2:
        return values.mean(0), values.mean(0)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, values.shape[0], size=(n, values.shape[0]))
    means = values[idx].mean(1)
    alpha = (1 - level) / 2
    return np.quantile(means, alpha, axis=0), np.quantile(means, 1 - alpha, axis=0)


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: mean of the values between the 25th and 75th percentiles (trimmed 25% each side)."""
    v = np.sort(np.asarray(values, dtype=float))
    k = int(np.floor(0.25 * len(v)))
    return float(v[k : len(v) - k].mean()) if len(v) > 2 * k else float(v.mean())


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) for a seed of X and a seed of Y drawn independently, ties counting 1/2: the
    Mann-Whitney U statistic over m*n, rliable's probability of improvement on one task."""
    return float(_poi(np.asarray(x, dtype=float)[None], np.asarray(y, dtype=float)[None])[0])


def _poi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Row-wise P(X > Y) of [B, m] against [B, n]."""
    diff = x[:, :, None] - y[:, None, :]
    return ((diff > 0) + 0.5 * (diff == 0)).mean((1, 2))


class Comparison(NamedTuple):
    """One algorithm's per-seed values against the reference's."""

    difference: float  # mean(x) - mean(y)
    difference_ci: tuple[float, float]
    improvement: float  # P(X > Y)
    improvement_ci: tuple[float, float]


def compare(x: np.ndarray, y: np.ndarray, n: int = RESAMPLES, seed: int = 0, level: float = LEVEL) -> Comparison:
    """Difference of means and probability of improvement of per-seed values `x` over `y`, each with
    a percentile bootstrap CI from resampling the seeds of x and of y independently."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    rng = np.random.default_rng(seed)
    xs = x[rng.integers(0, len(x), size=(n, len(x)))]
    ys = y[rng.integers(0, len(y), size=(n, len(y)))]
    alpha = (1 - level) / 2

    def ci(samples: np.ndarray) -> tuple[float, float]:
        return float(np.quantile(samples, alpha)), float(np.quantile(samples, 1 - alpha))

    return Comparison(
        float(x.mean() - y.mean()),
        ci(xs.mean(1) - ys.mean(1)),
        probability_of_improvement(x, y),
        ci(_poi(xs, ys)),
    )
