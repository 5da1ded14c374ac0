"""Per-tactic diagnostics of bsn runs: each tactic's entropy and temperature against environment steps.

Read from a run's metrics.csv (`tactic/NAME/entropy`, the negative mean log pi_i of the batch,
and `tactic/NAME/alpha`), logged every `log_every` steps once updates start. They explain a
result the return curve only shows: a tactic whose entropy collapsed, a temperature that fell
faster in one seed than in the others.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from bsn.runs.run_dir import RunDir, read_csv
from bsn.study.results import ResultsDB

_TACTIC = re.compile(r"tactic/(.+)/entropy")


class DiagnosticsError(Exception):
    """A folder asked for has no per-tactic metrics."""


class TacticCurves(NamedTuple):
    label: str  # "bsac seed 2"
    steps: np.ndarray
    entropy: dict[str, np.ndarray]  # tactic -> values at steps (NaN before updates start)
    alpha: dict[str, np.ndarray]


def tactic_curves(run_dir: str | Path, label: str | None = None) -> TacticCurves | None:
    """A run's per-tactic metrics, or None where it has none (an SB3 run, a run not started)."""
    files = RunDir(run_dir)
    if not files.metrics_file.is_file():
        return None
    rows = read_csv(files.metrics_file)
    tactics = [m.group(1) for name in (rows[0] if rows else {}) if (m := _TACTIC.fullmatch(name))]
    if not tactics:
        return None

    def column(name: str) -> np.ndarray:
        return np.array([float(r[name]) if r.get(name) else math.nan for r in rows])

    if label is None:
        config = files.config() if files.exists() else {}
        name = config.get("spec", {}).get("name", files.path.name)
        label = f"{name} seed {config['seed']}" if "seed" in config else name
    return TacticCurves(
        label,
        column("step"),
        {t: column(f"tactic/{t}/entropy") for t in tactics},
        {t: column(f"tactic/{t}/alpha") for t in tactics},
    )


def env_of_run(run_dir: str | Path) -> str:
    """The env a run trained on (its config.json), or "runs" where that is not recorded."""
    files = RunDir(run_dir)
    if not files.exists():
        return "runs"
    return files.config().get("spec", {}).get("robot", {}).get("env") or "runs"


def by_env(run_dirs: list[str | Path]) -> dict[str, list[TacticCurves]]:
    """The per-tactic metrics of the runs given, grouped by env; runs of one spec and seed are told
    apart by their folder names."""
    read = []
    for path in run_dirs:
        if (curves := tactic_curves(path)) is None:
            raise DiagnosticsError(f"{path}: no per-tactic metrics (not a bsn run directory, or no updates yet)")
        read.append((Path(path), curves))
    labels = [c.label for _, c in read]
    found: dict[str, list[TacticCurves]] = {}
    for path, curves in read:
        if labels.count(curves.label) > 1:
            curves = curves._replace(label=f"{curves.label} ({path.name})")
        found.setdefault(env_of_run(path), []).append(curves)
    return found


def workspace_runs(db: ResultsDB, env: str) -> list[TacticCurves]:
    """The per-tactic metrics of the bsn runs a workspace recorded for an env (run directories that
    have moved since, or SB3 runs, are left out)."""
    found = []
    for run in db.runs(env=env):
        if run["run_dir"] and (curves := tactic_curves(run["run_dir"], f"{run['algo']} seed {run['seed']}")):
            found.append(curves)
    return found


def plot_tactics(runs: list[TacticCurves], out: Path, title: str) -> Path:
    """One row per run: its tactics' entropies (left) and temperatures (right, log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(runs), 2, figsize=(8, 2.0 * len(runs) + 0.6), dpi=100, sharex=True, squeeze=False)
    for (left, right), run in zip(axes, runs, strict=True):
        for i, tactic in enumerate(run.entropy):
            color = f"C{i % 10}"
            left.plot(run.steps, run.entropy[tactic], lw=0.9, color=color, label=tactic)
            right.plot(run.steps, run.alpha[tactic], lw=0.9, color=color, label=tactic)
        left.set_title(f"{run.label}: entropy estimate, -mean log pi_i", fontsize=8)
        right.set_title(f"{run.label}: temperature alpha_i", fontsize=8)
        right.set_yscale("log")
        for ax in (left, right):
            ax.grid(alpha=0.3)
            ax.tick_params(which="both", labelsize=7)
        left.legend(fontsize=6, loc="best", ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("environment steps", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
