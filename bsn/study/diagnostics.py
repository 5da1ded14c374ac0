"""Per-tactic diagnostics of bsn runs: each tactic's entropy and temperature against environment steps.

Read from a run's metrics.csv (`tactic/NAME/entropy`, the negative mean log pi_i of the batch,
and `tactic/NAME/alpha`), logged every `log_every` steps once updates start. They explain a
result the return curve only shows: a tactic whose entropy collapsed, a temperature that fell
faster in one seed than in the others.

`bsn results export` keeps them in git beside the evaluations, as docs/results/ENV_tactics.csv,
one row per (algo, seed, step, tactic):

    algo, seed, step, tactic, entropy, alpha

each the mean of the run's logged values in the evaluation interval that ends at `step` (so the
file has the evaluations' grid, not the metrics' every-1,000-steps one), and `bsn plot --from`
draws each algorithm's mean over its seeds from that file alone.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from bsn.errors import BsnError
from bsn.storage.run_dir import RunDir, read_csv
from bsn.study.evaluations import labelled_runs, read_table, write_replacing_runs
from bsn.study.results import ResultsDB

FIELDS = ("algo", "seed", "step", "tactic", "entropy", "alpha")
SUFFIX = "_tactics.csv"

_TACTIC = re.compile(r"tactic/(.+)/entropy")


class DiagnosticsError(BsnError):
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
        values = []
        for line, r in enumerate(rows, start=2):  # line 1 is the header
            try:
                values.append(float(r[name]) if r.get(name) else math.nan)
            except (TypeError, ValueError):  # a cut-off last line, a cell that is not a number
                raise DiagnosticsError(
                    f"{files.metrics_file}:{line}: {name} is {r.get(name)!r}, not a number"
                ) from None
        return np.array(values)

    if label is None:
        config = run_config(run_dir) if files.exists() else {}
        name = config.get("spec", {}).get("name", files.path.name)
        label = f"{name} seed {config['seed']}" if "seed" in config else name
    return TacticCurves(
        label,
        column("step"),
        {t: column(f"tactic/{t}/entropy") for t in tactics},
        {t: column(f"tactic/{t}/alpha") for t in tactics},
    )


def run_config(run_dir: str | Path) -> dict:
    """A run's config.json, with the keys the diagnostics read checked (RunError where there is
    none or it is not JSON, DiagnosticsError where its spec is not one)."""
    files = RunDir(run_dir)
    config = files.config()
    spec = config.get("spec", {})
    if not isinstance(spec, dict) or not isinstance(spec.get("train") or {}, dict):
        raise DiagnosticsError(f"{files.config_file}: spec or spec.train is not a mapping")
    return config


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


def run_folder(db: ResultsDB, run) -> Path | None:
    """Where a workspace's run lives: the absolute folder it recorded, else the same run in the
    workspace's runs/ layout (a path recorded relative to another working directory, or a workspace
    that has moved), else a relative path as recorded."""
    recorded = Path(run["run_dir"]) if run["run_dir"] else None
    in_layout = db.path.parent / "runs" / run["env"] / run["algo"] / f"seed{run['seed']}-{run['steps']}"
    for folder in (recorded if recorded and recorded.is_absolute() else None, in_layout, recorded):
        if folder is not None and folder.is_dir():
            return folder
    return None


class WorkspaceRun(NamedTuple):
    algo: str
    seed: int
    folder: Path
    curves: TacticCurves


def workspace_runs(db: ResultsDB, env: str, include_unfinished: bool = True) -> list[WorkspaceRun]:
    """The bsn runs a workspace recorded for an env with their per-tactic metrics; SB3 runs and run
    directories that are gone are left out. Two runs of one algorithm and seed (budgets of 100k and
    1M) are one seed: the larger budget's run is the one kept, as in the evaluations."""
    found: dict[tuple[str, int], WorkspaceRun] = {}
    for run in sorted(db.runs(env=env), key=lambda r: (r["steps"], r["id"])):
        if run["status"] != "finished" and not include_unfinished:
            continue
        folder = run_folder(db, run)
        if folder and (curves := tactic_curves(folder, f"{run['algo']} seed {run['seed']}")):
            found[run["algo"], int(run["seed"])] = WorkspaceRun(run["algo"], int(run["seed"]), folder, curves)
    return list(found.values())


# -- the committed file ------------------------------------------------------------------------


class TacticRow(NamedTuple):
    algo: str
    seed: int
    step: int
    tactic: str
    entropy: float
    alpha: float

    @property
    def key(self) -> tuple[str, int, int, str]:
        return self.algo, self.seed, self.step, self.tactic


def csv_path(folder: str | Path, env: str) -> Path:
    return Path(folder) / f"{env}{SUFFIX}"


def on_grid(algo: str, seed: int, curves: TacticCurves, every: int, last_step: int | None = None) -> list[TacticRow]:
    """A run's tactic metrics averaged over each interval (k*every - every, k*every], the last one
    ending at the run's final step (where it evaluates last) when that is not a multiple of
    `every`; intervals with no logged value (before updates start) give no row."""
    rows = []
    window = np.ceil(curves.steps / every).astype(int) * every
    if last_step is not None:
        window = np.minimum(window, last_step)
    for end in np.unique(window):
        inside = window == end
        for tactic in curves.entropy:
            entropy, alpha = curves.entropy[tactic][inside], curves.alpha[tactic][inside]
            if np.isnan(entropy).all():
                continue
            rows.append(TacticRow(algo, seed, int(end), tactic, float(np.nanmean(entropy)), float(np.nanmean(alpha))))
    return rows


def _on_its_grid(algo: str, seed: int, folder: Path, curves: TacticCurves) -> list[TacticRow]:
    """on_grid with the evaluation interval and the final step the run trained with (config.json;
    the spec's default interval where the config does not say)."""
    from bsn.spec.models import TrainConfig

    config = run_config(folder)
    train = config.get("spec", {}).get("train") or {}
    every = train.get("eval_every", TrainConfig.model_fields["eval_every"].default)
    try:
        last = int(config["total_steps"]) if config.get("total_steps") is not None else None
        return on_grid(algo, seed, curves, int(every), last)
    except (TypeError, ValueError):
        raise DiagnosticsError(
            f"{RunDir(folder).config_file}: eval_every {every!r} or total_steps {config.get('total_steps')!r} "
            "is not a number"
        ) from None


def from_db(db: ResultsDB, env: str, include_unfinished: bool = True) -> list[TacticRow]:
    """The tactic metrics of a workspace's bsn runs of an env on each run's evaluation grid."""
    rows = []
    for run in workspace_runs(db, env, include_unfinished):
        rows += _on_its_grid(run.algo, run.seed, run.folder, run.curves)
    return sorted(rows, key=lambda r: r.key)


def from_run_dirs(run_dirs: Iterable[str | Path]) -> list[TacticRow]:
    """The tactic metrics of `bsn train` run directories (algo = the label or the spec's name, as
    evaluations.labelled_runs reads them), as from_db."""
    rows = []
    for algo, path, _ in labelled_runs(run_dirs):
        config = run_config(path)
        if curves := tactic_curves(path):
            rows += _on_its_grid(algo, int(config["seed"]), path, curves)
    return sorted(rows, key=lambda r: r.key)


def read(path: str | Path) -> list[TacticRow]:
    def make(r: dict) -> TacticRow:
        return TacticRow(r["algo"], int(r["seed"]), int(r["step"]), r["tactic"], float(r["entropy"]), float(r["alpha"]))

    return read_table(Path(path), FIELDS, "a tactics", make)


def export(source: ResultsDB | Iterable[TacticRow], folder: str | Path, env: str, include_unfinished: bool = True):
    """Write (or update) FOLDER/ENV_tactics.csv; as with the evaluations, each (algo, seed) the source
    has replaces that run's rows as a whole and the others are kept. Returns (path, rows in the file)."""
    path = csv_path(folder, env)
    new = from_db(source, env, include_unfinished) if isinstance(source, ResultsDB) else list(source)
    old = read(path) if path.exists() else []
    rows = write_replacing_runs(
        path, FIELDS, old, new, lambda r: (r.algo, r.seed, r.step, r.tactic, f"{r.entropy:.5g}", f"{r.alpha:.5g}")
    )
    return path, rows


def by_algorithm(rows: Iterable[TacticRow]) -> list[TacticCurves]:
    """One curve set per algorithm: each tactic's entropy averaged over the seeds that have the step,
    its temperature as their geometric mean (temperatures are compared on a log scale)."""
    grouped: dict[str, dict[tuple[int, str], list[TacticRow]]] = {}
    for r in rows:
        grouped.setdefault(r.algo, {}).setdefault((r.step, r.tactic), []).append(r)
    found = []
    for algo, cells in grouped.items():
        steps = sorted({step for step, _ in cells})
        tactics = list(dict.fromkeys(tactic for _, tactic in sorted(cells, key=lambda k: k[0])))
        seeds = {r.seed for cell in cells.values() for r in cell}
        entropy = {t: _over_seeds(cells, steps, t, lambda c: np.mean([r.entropy for r in c])) for t in tactics}
        alpha = {
            t: _over_seeds(cells, steps, t, lambda c: np.exp(np.mean(np.log([r.alpha for r in c])))) for t in tactics
        }
        label = f"{algo} ({len(seeds)} seed{'s' if len(seeds) != 1 else ''}, mean)"
        found.append(TacticCurves(label, np.array(steps), entropy, alpha))
    return found


def _over_seeds(cells: dict, steps: list[int], tactic: str, combine) -> np.ndarray:
    """combine(the seeds' rows) at each step; NaN at a step no seed has for this tactic."""
    return np.array([float(combine(cells[step, tactic])) if (step, tactic) in cells else math.nan for step in steps])


def joint_entropy(curves: TacticCurves) -> np.ndarray:
    """The joint policy's entropy estimate at each step: log pi(a) = sum_i log pi_i(a_i | parents),
    so the tactics' -mean log pi_i add up."""
    return np.sum(list(curves.entropy.values()), axis=0)


def plot_tactics(runs: list[TacticCurves], out: Path, title: str) -> Path:
    """One row per run: its tactics' entropies (left) and temperatures (right, log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        len(runs), 2, figsize=(8, 2.0 * len(runs) + 0.6), dpi=100, sharex=True, sharey="col", squeeze=False
    )  # one scale per column: rows are compared with each other
    for (left, right), run in zip(axes, runs, strict=True):
        for i, tactic in enumerate(run.entropy):
            color = f"C{i % 10}"
            left.plot(run.steps, run.entropy[tactic], lw=0.9, color=color, label=tactic)
            right.plot(run.steps, run.alpha[tactic], lw=0.9, color=color, label=tactic)
        if len(run.entropy) > 1:
            left.plot(run.steps, joint_entropy(run), lw=1.1, color="black", ls="--", label="sum")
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
