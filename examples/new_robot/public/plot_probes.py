"""Go1's gait probes as curves: each probe's evaluation return and forward distance against
environment steps (one seed each: no intervals), from the committed results.

    .venv/bin/python examples/new_robot/public/plot_probes.py LABEL... [--results examples/new_robot/results]
        [--env go1_walk] [--reference NAME=RETURN:METRES ...] [--out FILE.png]

A probe's distance comes from ENV_forward.csv where its run measured it (runs since 2026-12-23);
`--reference` draws a dashed line, e.g. what the generator alone does (zero_action.py).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bsn.study import evaluations, forward  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("labels", nargs="+")
    parser.add_argument("--results", type=Path, default=Path("examples/new_robot/results"))
    parser.add_argument("--env", default="go1_walk")
    parser.add_argument("--reference", action="append", default=[], help="NAME=RETURN:METRES")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    returns = evaluations.read(evaluations.csv_path(args.results, args.env))
    path = forward.csv_path(args.results, args.env)
    distances = forward.read(path) if path.exists() else []
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for label in args.labels:
        rows = [r for r in returns if r.algo == label and r.seed == 0]
        if not rows:
            raise SystemExit(f"{label}: no seed-0 evaluations in {evaluations.csv_path(args.results, args.env)}")
        (line,) = left.plot([r.step for r in rows], [r.mean for r in rows], label=label)
        moved = [r for r in distances if r.algo == label and r.seed == 0]
        if moved:
            right.plot([r.step for r in moved], [r.mean for r in moved], color=line.get_color(), label=label)
    for reference, style in zip(args.reference, ["--", ":", "-."] * 3, strict=False):
        name, values = reference.split("=")
        ret, metres = (float(v) for v in values.split(":"))
        left.axhline(ret, linestyle=style, color="grey", label=name)
        right.axhline(metres, linestyle=style, color="grey", label=name)
    left.set(xlabel="environment steps", ylabel="evaluation return (10 episodes)", title=f"{args.env}: return")
    right.set(xlabel="environment steps", ylabel="forward distance per episode (m)", title="distance (measured runs)")
    left.legend(fontsize=8)
    if right.get_lines():
        right.legend(fontsize=8)
    fig.tight_layout()
    out = args.out or args.results / f"{args.env}_probes.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
