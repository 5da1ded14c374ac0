"""Per seed, from committed results (ENV_evaluations.csv and the ENV_forward.csv beside it): the return and
mean forward distance at the last evaluation, that evaluation's shortest episode distance, the lowest
evaluation from a step on, and which evaluations from that step fell under a threshold (a walk that
toggled to standing shows as a return near the healthy bonus and no distance).

    .venv/bin/python examples/new_robot/public/seed_table.py examples/new_robot/results/dm_quadruped_walk_evaluations.csv \
        [--from-step 40000] [--below 1000]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def seed_table(evaluations_csv: Path, from_step: int, below: float) -> list[dict]:
    """One dict per (algo, seed), in the CSV's order."""
    forward_csv = evaluations_csv.with_name(evaluations_csv.name.replace("_evaluations.csv", "_forward.csv"))
    forward = {
        (r["algo"], r["seed"], int(r["step"])): [float(x) for x in r["forward"].split()] for r in _rows(forward_csv)
    }
    runs: dict[tuple[str, str], list[tuple[int, float]]] = {}
    for r in _rows(evaluations_csv):
        runs.setdefault((r["algo"], r["seed"]), []).append((int(r["step"]), float(r["mean_return"])))
    table = []
    for (algo, seed), evaluations in runs.items():
        evaluations.sort()
        last_step, last_return = evaluations[-1]
        last_forward = forward.get((algo, seed, last_step), [float("nan")])
        late = [(step, value) for step, value in evaluations if step >= from_step]
        table.append({
            "algo": algo,
            "seed": seed,
            "step": last_step,
            "return": last_return,
            "forward": sum(last_forward) / len(last_forward),
            "worst_forward": min(last_forward),
            "lowest_late": min(late, key=lambda e: e[1]) if late else None,
            "under": [step for step, value in late if value < below],
            "late": len(late),
        })
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("evaluations_csv", type=Path)
    parser.add_argument("--from-step", type=int, default=40000)
    parser.add_argument("--below", type=float, default=1000.0)
    args = parser.parse_args()
    for row in seed_table(args.evaluations_csv, args.from_step, args.below):
        lowest = "-" if row["lowest_late"] is None else f"{row['lowest_late'][1]:,.0f} at {row['lowest_late'][0]:,}"
        under = ", ".join(f"{step // 1000}k" for step in row["under"]) or "none"
        print(
            f"{row['algo']} seed {row['seed']}: at {row['step']:,} {row['return']:,.0f}, {row['forward']:+.1f} m "
            f"(worst episode {row['worst_forward']:+.1f}); from {args.from_step:,}: lowest {lowest}, "
            f"{len(row['under'])} of {row['late']} under {args.below:,.0f} ({under})"
        )


if __name__ == "__main__":
    main()
