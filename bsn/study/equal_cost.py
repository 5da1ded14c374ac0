"""Two algorithms at equal compute instead of equal samples.

A CrossQ step costs more than a SAC step (1.1-1.3x on one thread of a CPU, more with wide critics), so
"ahead at 100k steps" does not yet say which to run for an hour. Given `cost_ratio` = the dearer algorithm's seconds per environment step
over the cheaper one's (measured in one run on one CPU: `benchmarks/bench_speed.py --part 5`), the
cheaper one's return at step S is set against the dearer one's at S / cost_ratio: the same wall-clock
time. The dearer one is read at its last evaluation at or before S / cost_ratio (never interpolated
upward), and its "last 20%" window is the cheaper one's, divided by the ratio. S is the cheaper
one's last evaluation that the dearer one's runs reached the equal of: a dearer run cut short
moves S back, rather than setting a long run against a short one.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bsn.study.report import LATE_FRACTION, Curves, at_or_before
from bsn.study.stats import Comparison, compare


class EqualCost(NamedTuple):
    """The dearer algorithm against the cheaper one when both spent the cheaper one's `cheap_steps`."""

    cheap_where: str  # the cheaper algorithm's evaluation: "S" or a window "(A, B]"
    dear_where: str  # the dearer one's in the same wall-clock time
    cheap: np.ndarray  # per seed
    dear: np.ndarray  # per seed
    comparison: Comparison  # dear - cheap


def equal_cost(curves: Curves, cheap: str, dear: str, cost_ratio: float) -> list[EqualCost]:
    """`dear` against `cheap` at `cheap`'s last evaluation step S that `dear` ran long enough to match
    (S / cost_ratio <= dear's last step) and over the last 20% of S, each at equal wall-clock. Rows are
    left out where `dear` has no evaluation early enough."""
    for algo in (cheap, dear):
        if algo not in curves.steps or not len(curves.steps[algo]):
            raise ValueError(f"{curves.env}: no evaluations of {algo!r} (have: {', '.join(sorted(curves.steps))})")
    if not cost_ratio >= 1:
        raise ValueError(
            f"cost_ratio is the dearer one's cost per step over the cheaper one's, at least 1: got {cost_ratio} "
            "(swap cheap and dear)"
        )
    cheap_steps, cheap_returns = curves.steps[cheap], curves.returns[cheap]
    dear_steps, dear_returns = curves.steps[dear], curves.returns[dear]
    matched = np.nonzero(cheap_steps / cost_ratio <= dear_steps[-1])[0]
    if not len(matched):
        return []
    i = int(matched[-1])
    final = int(cheap_steps[i])
    rows = []
    j = at_or_before(dear_steps, final / cost_ratio)
    if j is not None:
        rows.append(_row(f"{final:,}", f"{dear_steps[j]:,}", cheap_returns[:, i], dear_returns[:, j]))
    late_from = int((1 - LATE_FRACTION) * final)
    cheap_late = (cheap_steps > late_from) & (cheap_steps <= final)
    dear_late = (dear_steps > late_from / cost_ratio) & (dear_steps <= final / cost_ratio)
    if cheap_late.any() and dear_late.any():
        rows.append(
            _row(
                f"average of ({late_from:,}, {final:,}]",
                f"average of ({late_from / cost_ratio:,.0f}, {final / cost_ratio:,.0f}]",
                cheap_returns[:, cheap_late].mean(1),
                dear_returns[:, dear_late].mean(1),
            )
        )
    return rows


def _row(cheap_where: str, dear_where: str, cheap: np.ndarray, dear: np.ndarray) -> EqualCost:
    return EqualCost(cheap_where, dear_where, cheap, dear, compare(dear, cheap))


def table(curves: Curves, cheap: str, dear: str, cost_ratio: float) -> str:
    """Markdown table of `equal_cost`, with the cost ratio it assumed."""
    rows = equal_cost(curves, cheap, dear, cost_ratio)  # first: it names a label with no evaluations
    n, m = curves.returns[cheap].shape[0], curves.returns[dear].shape[0]
    lines = [
        f"| {curves.env}, equal wall-clock: {dear} costs {cost_ratio:.2f}x {cheap} per step | {cheap}, {n} seeds "
        f"| {dear} in the same time | {dear}, {m} seeds | {dear} - {cheap} [95% CI] | P({dear} better) [95% CI] |",
        "|---|---:|---|---:|---:|---:|",
    ]
    for r in rows:
        c = r.comparison
        (dl, dh), (pl, ph) = c.difference_ci, c.improvement_ci
        lines.append(
            f"| {r.cheap_where} | {r.cheap.mean():,.0f} | {r.dear_where} | {r.dear.mean():,.0f} "
            f"| {c.difference:+,.0f} [{dl:+,.0f}, {dh:+,.0f}] | {c.improvement:.2f} [{pl:.2f}, {ph:.2f}] |"
        )
    return "\n".join(lines) + "\n"
