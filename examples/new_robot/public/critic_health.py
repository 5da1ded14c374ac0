"""Whether a run's critic stayed healthy: per window of training steps, the median and the largest critic
loss and the median mean Q, from the run's metrics.csv (logged every 1,000 steps), beside the mean
deterministic evaluation return in that window.

    .venv/bin/python examples/new_robot/public/critic_health.py RUN_DIR [RUN_DIR ...] [--window 10000]

A critic that diverges shows as a loss that grows by orders of magnitude while Q falls (Spot's first
residual trot run: median 0.7 at (20k, 30k], then 3.5, 35, 151, 631).
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
from pathlib import Path


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def windows(run_dir: Path, window: int) -> list[tuple[int, int, float, float, float, float]]:
    """(start, end, median critic loss, max critic loss, median mean Q, mean evaluation return) per
    window (start, end] that has metrics; the evaluation column is nan where no evaluation fell in it."""
    metrics = [
        (int(r["step"]), _number(r["losses/critic"]), _number(r["charts/q_mean"]))
        for r in _rows(run_dir / "metrics.csv")
    ]
    evaluations = [(int(r["step"]), float(r["mean_return"])) for r in _rows(run_dir / "evaluations.csv")]
    out = []
    if not metrics:
        return out
    last = max(step for step, _, _ in metrics)
    for start in range(0, last, window):
        end = start + window
        losses = [loss for step, loss, _ in metrics if start < step <= end and not math.isnan(loss)]
        qs = [q for step, _, q in metrics if start < step <= end and not math.isnan(q)]
        if not losses:
            continue
        returns = [value for step, value in evaluations if start < step <= end]
        out.append(
            (
                start,
                end,
                statistics.median(losses),
                max(losses),
                statistics.median(qs) if qs else math.nan,
                statistics.fmean(returns) if returns else math.nan,
            )
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", type=Path, nargs="+")
    parser.add_argument("--window", type=int, default=10_000, help="training steps per row")
    args = parser.parse_args()
    if args.window < 1000:
        parser.error("--window must be at least 1000 (metrics are logged every 1,000 steps)")
    for run_dir in args.run_dirs:
        if not (run_dir / "metrics.csv").is_file():
            parser.error(f"{run_dir}: no metrics.csv (not a bsn run directory?)")
        print(f"{run_dir}")
        print(f"  {'steps':>15} {'critic loss median':>19} {'max':>9} {'Q median':>9} {'eval return':>12}")
        for start, end, median, largest, q, value in windows(run_dir, args.window):
            print(f"  {f'({start // 1000}k, {end // 1000}k]':>15} {median:19.2f} {largest:9.1f} {q:9.1f} {value:12.0f}")


if __name__ == "__main__":
    main()
