"""What `bsn plot` draws, per env: the learning curves, the tables of returns and comparisons
(report.draw), and each tactic's entropy and temperature (diagnostics) - from a workspace's
results.db, from the CSVs `bsn results export` writes, or from run directories.

Each function writes its pictures, says what it wrote through `log` and what it could not draw
through `warn`, and raises a BsnError for input it cannot read.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from bsn.study import diagnostics, forward
from bsn.study.evaluations import EvaluationsError, RunRecord, find, read_runs, runs_from_db, runs_path
from bsn.study.report import Curves, draw, forward_curves, load_csv, load_curves, parse_reference
from bsn.study.results import ResultsDB

Log = Callable[[str], None]


def from_run_dirs(run_dirs: Sequence[Path], target: Path, log: Log) -> list[Path]:
    """ENV_tactics.png for each env of the bsn runs given."""
    written = []
    for env, found in sorted(diagnostics.by_env(run_dirs).items()):
        written.append(diagnostics.plot_tactics(found, target / f"{env}_tactics.png", env))
        log(f"wrote {written[-1]}")
    return written


def from_csvs(
    csvs: Sequence[Path],
    folder: Path | None,
    envs: Sequence[str],
    out_dir: Path | None,
    references: list[str],
    tactics: bool,
    log: Log,
    warn: Log,
) -> None:
    """The ENV_evaluations.csv files given and those in `folder` (only `envs`, if given), each drawn
    beside it or into `out_dir`, with ENV_tactics.png where an ENV_tactics.csv lies beside it
    (`tactics`: say where none does) and the forward distance's figures and tables (ENV_forward.*)
    where an ENV_forward.csv does."""
    sources = [*csvs, *(find(folder) if folder else [])]
    if not sources:
        raise EvaluationsError(f"{folder}: no *_evaluations.csv here")
    for path in sources:
        curves = load_csv(path)
        if envs and curves.env not in envs:
            continue
        target = out_dir or path.parent
        env_figures(curves, target, references, read_runs(runs_path(path.parent, curves.env)), log, warn)
        committed_tactics(path.parent, curves.env, target, tactics, log, warn)
        if (distances := forward.csv_path(path.parent, curves.env)).exists():
            try:
                walked = forward_curves(distances)
            except EvaluationsError as exc:  # the returns are drawn; one bad file does not stop the folder
                warn(f"{exc}: no forward-distance figures for {curves.env}")
                continue
            env_figures(walked, target, references, (), log, warn, returns=curves)


def from_workspace(
    workspace: Path,
    envs: Sequence[str],
    target: Path,
    references: list[str],
    finished_only: bool,
    tactics: bool,
    log: Log,
    warn: Log,
) -> None:
    """Every env of a workspace's results.db (or `envs`), with the tactics of its bsn runs if asked."""
    db = ResultsDB.open_existing(workspace)
    for env in envs or sorted({r["env"] for r in db.runs()}):
        curves = load_curves(db, env, include_unfinished=not finished_only)
        if not curves.steps:
            warn(f"{env}: no evaluations yet")
            continue
        env_figures(curves, target, references, runs_from_db(db, env), log, warn)
        if not tactics:
            continue
        found = [run.curves for run in diagnostics.workspace_runs(db, env)]
        if not found:
            warn(f"{env}: no bsn run directory with per-tactic metrics here")
        else:
            log(f"wrote {diagnostics.plot_tactics(found, target / f'{env}_tactics.png', env)}")


def env_figures(
    curves: Curves,
    target: Path,
    references: list[str],
    runs: Iterable[RunRecord],
    log: Log,
    warn: Log,
    returns: Curves | None = None,
) -> list[Path]:
    """One env's curves, seeds and tables; the report's text goes to `log`, a reference that names no
    algorithm there to `warn`. `returns`: these are its forward distances, so only an algorithm with
    returns and no distances is worth a word (one without either was warned of with the returns)."""
    written, text = draw(curves, target, references, runs)
    log(text)
    for label, rows in map(parse_reference, references):
        for name in [label, *(rows or [])]:
            if name in curves.steps:
                continue
            if returns is not None:  # distances: an algorithm missing from the returns was warned of there
                if name in returns.steps:
                    warn(f"{curves.env}: {name!r} has returns but no forward distances, so no distance comparison")
            elif name == label:
                warn(f"{curves.env}: no algorithm labelled {label!r}, so no comparison table (--reference LABEL)")
            else:
                warn(f"{curves.env}: no algorithm labelled {name!r} to compare with {label}")
    log("wrote " + ", ".join(str(p) for p in written))
    return written


def committed_tactics(folder: Path, env: str, target: Path, asked: bool, log: Log, warn: Log) -> Path | None:
    """ENV_tactics.png from FOLDER/ENV_tactics.csv, where `bsn results export` wrote one: each
    algorithm's tactics averaged over its seeds. `asked`: warn when there is no such file."""
    path = diagnostics.csv_path(folder, env)
    if not path.exists():
        if asked:
            warn(f"{env}: no {path.name} in {folder} (bsn results export writes it from a workspace)")
        return None
    curves = diagnostics.by_algorithm(diagnostics.read(path))
    if not curves:
        warn(f"{path}: no rows, so no {env}_tactics.png")
        return None
    title = f"{env}: per-tactic entropy and temperature, mean over seeds"
    written = diagnostics.plot_tactics(curves, target / f"{env}_tactics.png", title)
    log(f"wrote {written}")
    return written
