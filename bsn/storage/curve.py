"""Learning-curve pictures from a run's evaluations.csv (x = environment steps)."""

from __future__ import annotations

from pathlib import Path

from bsn.storage.run_dir import read_csv


def plot_learning_curve(evaluations_csv: Path, out: Path, title: str = "") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_csv(evaluations_csv)
    steps = [int(r["step"]) for r in rows]
    mean = [float(r["mean_return"]) for r in rows]
    std = [float(r["std_return"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=110)
    ax.plot(steps, mean, marker="o", markersize=3, label="deterministic eval (mean)")
    ax.fill_between(
        steps,
        [m - s for m, s in zip(mean, std, strict=True)],
        [m + s for m, s in zip(mean, std, strict=True)],
        alpha=0.2,
        label="± std over episodes",
    )
    ax.set_xlabel("environment steps")
    ax.set_ylabel("return")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return Path(out)
