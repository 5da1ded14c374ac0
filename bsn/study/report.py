"""Learning curves and return tables over seeds, from the results store.

Curves: x = environment steps; per algorithm the mean over seeds and a 95% percentile
bootstrap confidence band (2,000 resamples of the seeds, fixed RNG seed). Tables: at
fixed budgets, the mean, the interquartile mean (IQM: mean of the middle 50% of seeds,
as in rliable) and the bootstrap CI of the mean; and the same statistics of each seed's
average over its evaluations in the last 20% of the common budget, which one unlucky
evaluation moves far less than a single point.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bsn.study.results import ResultsDB

TABLE_STEPS = (100_000, 300_000, 1_000_000)
LATE_FRACTION = 0.2  # the "last 20%" column averages evaluations after 80% of the budget


@dataclass
class Curves:
    env: str
    steps: dict[str, np.ndarray]  # algo -> eval steps common to all its seeds
    returns: dict[str, np.ndarray]  # algo -> [seeds, steps] mean evaluation returns


def load_curves(db: ResultsDB, env: str, include_unfinished: bool = True) -> Curves:
    per_algo: dict[str, list[dict[int, float]]] = {}
    for run in db.runs(env=env):
        if run["status"] != "finished" and not include_unfinished:
            continue
        points = {int(e["step"]): float(e["mean"]) for e in db.evals(run["id"])}
        if points:
            per_algo.setdefault(run["algo"], []).append(points)
    steps, returns = {}, {}
    for algo, runs in per_algo.items():
        common = sorted(set.intersection(*(set(r) for r in runs)))
        steps[algo] = np.array(common)
        returns[algo] = np.array([[r[s] for s in common] for r in runs])
    return Curves(env, steps, returns)


def bootstrap_ci(values: np.ndarray, n: int = 2000, seed: int = 0, level: float = 0.95) -> tuple:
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


def plot(curves: Curves, out_stem: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    for algo in sorted(curves.steps):
        x, y = curves.steps[algo], curves.returns[algo]
        if not len(x):
            continue
        low, high = bootstrap_ci(y)
        ax.plot(x, y.mean(0), label=f"{algo} (n={y.shape[0]})")
        ax.fill_between(x, low, high, alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("evaluation return (deterministic)")
    ax.set_title(f"{curves.env}: mean and 95% bootstrap CI over seeds")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    written = []
    for ext in ("png", "svg"):
        path = Path(f"{out_stem}.{ext}")
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path)
        written.append(path)
    plt.close(fig)
    return written


def plot_seeds(curves: Curves, out_stem: Path) -> Path:
    """One panel per algorithm with every seed's curve and their mean: what a band over three
    seeds hides (a seed stuck on a plateau, single evaluations that swing by hundreds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    algos = [a for a in sorted(curves.steps) if len(curves.steps[a])]
    cols = min(3, len(algos))
    rows = -(-len(algos) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.6 * rows), dpi=110, sharex=True, sharey=True)
    axes = np.atleast_1d(axes).ravel()
    for ax, algo in zip(axes, algos, strict=False):
        x, y = curves.steps[algo], curves.returns[algo]
        for seed_curve in y:
            ax.plot(x, seed_curve, lw=0.9, alpha=0.7)
        ax.plot(x, y.mean(0), color="black", lw=1.8)  # the mean
        ax.set_title(f"{algo} ({y.shape[0]} seeds)", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[len(algos) :]:
        ax.axis("off")
    for ax in axes[(rows - 1) * cols :]:
        ax.set_xlabel("environment steps")
    for ax in axes[::cols]:
        ax.set_ylabel("eval return")
    fig.suptitle(f"{curves.env}: every seed", fontsize=10)
    fig.tight_layout()
    path = Path(f"{out_stem}_seeds.png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def _at(steps: np.ndarray, budget: int) -> int | None:
    """Index of the last evaluation at or before `budget`."""
    where = np.nonzero(steps <= budget)[0]
    return int(where[-1]) if len(where) else None


def table(curves: Curves, budgets: tuple[int, ...] = TABLE_STEPS) -> str:
    """Markdown table of returns at the fixed budgets every algorithm reached, and at the final common step."""
    finals = [int(s[-1]) for s in curves.steps.values() if len(s)]
    final = min(finals) if finals else 0
    columns = [b for b in budgets if b <= final] + ([final] if final and final not in budgets else [])
    late_from = int((1 - LATE_FRACTION) * final)
    headers = [f"{b:,} steps: mean [95% CI] (IQM)" for b in columns]
    if final:
        headers.append(f"average of evaluations in ({late_from:,}, {final:,}]: mean [95% CI] (IQM)")
    lines = [f"| {curves.env} | seeds | " + " | ".join(headers) + " |", "|---|---:|" + "---:|" * len(headers)]
    for algo in sorted(curves.steps):
        steps, returns = curves.steps[algo], curves.returns[algo]
        per_seed = [returns[:, i] if (i := _at(steps, b)) is not None else None for b in columns]
        if final:
            late = (steps > late_from) & (steps <= final)
            per_seed.append(returns[:, late].mean(1) if late.any() else None)
        cells = ["-" if vals is None else _summary(vals) for vals in per_seed]
        lines.append(f"| {algo} | {returns.shape[0]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _summary(per_seed: np.ndarray) -> str:
    low, high = bootstrap_ci(per_seed[:, None])
    return f"{per_seed.mean():.0f} [{float(low[0]):.0f}, {float(high[0]):.0f}] ({iqm(per_seed):.0f})"
