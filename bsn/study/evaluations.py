"""Every evaluation of a study, one CSV per env, small enough to keep in git.

docs/results/ENV_evaluations.csv has one row per evaluation:

    algo, seed, step, mean_return, std_return, returns, commit

`returns` holds every episode's return (space-separated, 3 decimals, as in a run's
evaluations.csv); mean and std keep full precision, so figures and tables drawn from the
file are the ones drawn from results.db. `commit` is the bsn checkout that ran the run
("unknown" for runs recorded before commits were, "-dirty" for uncommitted changes); a run
resumed from another checkout lists each, in order, space-separated (and its `cpu` each CPU,
joined by " + "). Runs resumed before 2026-12-17 list only the last.

Rows are keyed by (algo, seed, step). Exporting into an existing file replaces every row of
each (algo, seed) the workspace has, as a whole (one run's rows, never two runs' mixed), and
keeps the other rows, so a later export with more seeds never loses runs that are no longer
in the workspace.

Beside it, docs/results/ENV_runs.csv has one row per run:

    algo, seed, steps, status, spec_hash, commit, wall_h, cpu

what ran, for how long and where; `bsn compare --committed docs/results` skips the runs
recorded there as finished with the same spec, so a study spread over sessions and machines
does not run again what is already in git.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

from bsn.errors import BsnError, SpecError
from bsn.study.results import ResultsDB

# How a resumed run's record lists every checkout and CPU that ran a part of it, in order.
SEGMENT_SEPARATORS = {"commit": " ", "cpu": " + "}

FIELDS = ("algo", "seed", "step", "mean_return", "std_return", "returns", "commit")
SUFFIX = "_evaluations.csv"
RUN_FIELDS = ("algo", "seed", "steps", "status", "spec_hash", "commit", "wall_h", "cpu")
RUNS_SUFFIX = "_runs.csv"


LABEL = re.compile(r"[A-Za-z0-9_.+-]+")  # what --reference REF=A,B and CSV cells carry unquoted


class EvaluationsError(BsnError):
    """An evaluations CSV that cannot be read."""


class Evaluation(NamedTuple):
    algo: str
    seed: int
    step: int
    mean: float
    std: float
    returns: tuple[float, ...]
    commit: str

    @property
    def key(self) -> tuple[str, int, int]:
        return self.algo, self.seed, self.step


class RunRecord(NamedTuple):
    """One run of a study: its budget, how it ended, the spec and code it ran, where and how long."""

    algo: str
    seed: int
    steps: int
    status: str
    spec_hash: str  # "" for SB3 baselines
    commit: str
    wall_h: float
    cpu: str

    @property
    def key(self) -> tuple[str, int, int]:
        return self.algo, self.seed, self.steps


class Export(NamedTuple):
    """What one export did to one file."""

    path: Path
    rows: int  # in the file now
    added: int
    changed: int
    kept: int  # rows of the (algo, seed)s the workspace does not have, kept from the file
    dropped: int = 0  # rows of an (algo, seed) the workspace has again that its run does not have


def csv_path(folder: str | Path, env: str) -> Path:
    return Path(folder) / f"{env}{SUFFIX}"


def env_of(path: str | Path) -> str:
    """Walker2d-v5_evaluations.csv -> Walker2d-v5 (any other name: its stem)."""
    name = Path(path).name
    return name[: -len(SUFFIX)] if name.endswith(SUFFIX) else Path(path).stem


def find(folder: str | Path) -> list[Path]:
    """The ENV_evaluations.csv files in a folder, by env."""
    return sorted(Path(folder).glob(f"*{SUFFIX}"))


def from_db(db: ResultsDB, env: str, include_unfinished: bool = True) -> list[Evaluation]:
    """Every evaluation of an env in a results store, sorted by key. Two runs of one algorithm and
    seed (budgets of 100k and 1M) are one seed, not two: where both evaluated a step, the run with
    the larger budget gives the row (it is the one a study goes on with)."""
    rows: dict[tuple, Evaluation] = {}
    runs = sorted(db.runs(env=env), key=lambda r: (r["steps"], r["id"]))
    for run in runs:
        if run["status"] != "finished" and not include_unfinished:
            continue
        commit = json.loads(run["versions"] or "{}").get("commit", "unknown")
        for e in db.evals(run["id"]):
            row = Evaluation(
                run["algo"],
                int(run["seed"]),
                int(e["step"]),
                float(e["mean"]),
                float(e["std"]),
                tuple(json.loads(e["returns"])),
                commit,
            )
            rows[row.key] = row
    return [rows[k] for k in sorted(rows)]


def labelled_runs(items: Iterable[str | Path]) -> list[tuple[str, Path, dict]]:
    """(algo, run directory, its config.json) per `bsn results export` item: RUN_DIR (algo = the spec's
    name) or LABEL=RUN_DIR. A run trained with `--set` changes is refused unlabelled: under its spec's
    name its rows would replace, in the CSV, those of the run of the spec as written."""
    from bsn.storage.run_dir import RunDir

    out = []
    seen: dict[tuple[str, int], str] = {}
    for item in items:
        text = str(item)
        label, path = None, Path(text)
        if "=" in text and not path.exists():  # a run directory whose name holds '=' stays a path
            label, _, rest = text.partition("=")
            path = Path(rest)
            if not LABEL.fullmatch(label):
                raise EvaluationsError(
                    f"{text}: no such run directory, and {label!r} before '=' is not a label "
                    "(letters, digits and . _ + - only)"
                )
        run = RunDir(path)
        config = run.config()  # RunError for a folder that holds no run
        try:
            changed = {} if label is not None else run.overridden()
        except SpecError as exc:
            raise EvaluationsError(
                f"cannot tell whether {path} was trained with --set changes: its spec.yaml no longer "
                f"validates ({exc}); export it as LABEL={path}"
            ) from None
        if changed:
            name = config["spec"]["name"]
            what = ", ".join(
                f"{key} {ran!r}" if written is None else f"{key} {written!r} -> {ran!r}"
                for key, (written, ran) in changed.items()
            )
            raise EvaluationsError(
                f"{path} was trained with changes to its spec ({what}): give it a label of its own, "
                f"LABEL={path}, so that its rows do not replace those of {name} as written"
            )
        algo = label if label is not None else config["spec"]["name"]
        key = (algo, int(config["seed"]))
        if key in seen:
            raise EvaluationsError(f"{seen[key]} and {path} are both {algo} seed {key[1]}")
        seen[key] = str(path)
        out.append((algo, path, config))
    return out


def from_run_dirs(run_dirs: Iterable[str | Path]) -> list[Evaluation]:
    """Every evaluation of `bsn train` run directories (items as `labelled_runs` reads them): algo = the
    label or the spec's name, seed and commit as the run recorded them."""
    from bsn.storage.run_dir import RunDir, read_json

    rows: dict[tuple, Evaluation] = {}
    for algo, path, config in labelled_runs(run_dirs):
        run = RunDir(path)
        versions = read_json(run.versions_file) if run.versions_file.is_file() else {}
        for e in run.evaluations():
            row = Evaluation(
                algo,
                int(config["seed"]),
                e["step"],
                e["mean"],
                e["std"],
                tuple(e["returns"]),
                versions.get("commit", "unknown"),
            )
            rows[row.key] = row
    return [rows[k] for k in sorted(rows)]


def write_replacing_runs(path: Path, fields: tuple[str, ...], old: list, new: list, cells) -> int:
    """Write a per-run CSV in which each (algo, seed) of `new` replaces that run's rows of `old` as a whole
    and the other runs' rows are kept, sorted by key, each row as `cells(row)`; no file when there are
    no rows. Returns the rows written."""
    replaced = {(r.algo, r.seed) for r in new}
    merged = sorted([r for r in old if (r.algo, r.seed) not in replaced] + list(new), key=lambda r: r.key)
    if not merged:
        return 0
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")  # \n: the file lives in git
        writer.writerow(fields)
        writer.writerows(cells(r) for r in merged)
    return len(merged)


def read_table(path: Path, fields: tuple[str, ...], kind: str, make) -> list:
    """The rows of one of this module's CSVs, each through `make(row dict)`, sorted by key; a file
    without the columns, or with a value that is not a number, is an EvaluationsError naming it."""
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            missing = [name for name in fields if name not in (reader.fieldnames or [])]
            if missing:
                raise EvaluationsError(f"{path}: not {kind} CSV (no column {', '.join(missing)})")
            rows, first_line = [], {}
            for r in reader:
                row = make(r)
                if row.key in first_line:  # two rows for one key: which is right cannot be told
                    raise EvaluationsError(
                        f"{path}: line {reader.line_num}: a second row for {' '.join(map(str, row.key))} "
                        f"(the first is on line {first_line[row.key]})"
                    )
                first_line[row.key] = reader.line_num
                rows.append(row)
    except OSError as exc:
        raise EvaluationsError(f"{path}: {exc.strerror or exc}") from None
    except ValueError as exc:  # a number that is not one
        raise EvaluationsError(f"{path}: line {reader.line_num}: {exc}") from None
    except (TypeError, AttributeError):  # a line with fewer cells than the header: None for the rest
        raise EvaluationsError(f"{path}: line {reader.line_num}: fewer cells than columns") from None
    return sorted(rows, key=lambda r: r.key)


def read(path: str | Path) -> list[Evaluation]:
    def make(r: dict) -> Evaluation:
        returns = tuple(float(x) for x in r["returns"].split())
        numbers = (float(r["mean_return"]), float(r["std_return"]), *returns)
        if not all(math.isfinite(x) for x in numbers):
            raise ValueError("mean_return, std_return and returns must be finite numbers")
        return Evaluation(
            r["algo"],
            int(r["seed"]),
            int(r["step"]),
            float(r["mean_return"]),
            float(r["std_return"]),
            returns,
            r["commit"],
        )

    return read_table(Path(path), FIELDS, "an evaluations", make)


def write(path: str | Path, rows: Iterable[Evaluation]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")  # \n: the file lives in git
        writer.writerow(FIELDS)
        writer.writerows(_cells(r) for r in sorted(rows, key=lambda r: r.key))


def _cells(row: Evaluation) -> tuple[str, ...]:
    """One row as written; repr keeps mean and std exact."""
    returns = " ".join(f"{x:.3f}" for x in row.returns)
    return row.algo, str(row.seed), str(row.step), repr(row.mean), repr(row.std), returns, row.commit


def export(
    source: ResultsDB | Iterable[Evaluation], folder: str | Path, env: str, include_unfinished: bool = True
) -> Export:
    """Write (or update) FOLDER/ENV_evaluations.csv from a results store (or from evaluations already
    read, e.g. `from_run_dirs`), merging with its rows."""
    path = csv_path(folder, env)
    old = {r.key: r for r in read(path)} if path.exists() else {}
    rows = from_db(source, env, include_unfinished) if isinstance(source, ResultsDB) else source
    new = {r.key: r for r in rows}
    replaced = {(algo, seed) for algo, seed, _ in new}
    changed = sum(1 for k, r in new.items() if k in old and _cells(old[k]) != _cells(r))
    kept = {k: r for k, r in old.items() if k[:2] not in replaced}
    dropped = len(old) - len(kept) - len(old.keys() & new.keys())
    merged = kept | new
    write(path, merged.values())
    return Export(path, len(merged), len(new.keys() - old.keys()), changed, len(kept), dropped)


def runs_path(folder: str | Path, env: str) -> Path:
    return Path(folder) / f"{env}{RUNS_SUFFIX}"


def runs_from_db(db: ResultsDB, env: str) -> list[RunRecord]:
    records = []
    for run in db.runs(env=env):
        versions = json.loads(run["versions"] or "{}")
        records.append(
            RunRecord(
                run["algo"],
                int(run["seed"]),
                int(run["steps"]),
                run["status"],
                run["spec_hash"] or "",
                versions.get("commit", "unknown"),
                round((run["wall_s"] or 0.0) / 3600, 3),
                versions.get("cpu", "unknown"),
            )
        )
    return sorted(records, key=lambda r: r.key)


def read_runs(path: str | Path) -> list[RunRecord]:
    """The run records of an ENV_runs.csv; an absent file has none."""
    path = Path(path)
    if not path.exists():
        return []

    def make(r: dict) -> RunRecord:
        return RunRecord(
            r["algo"],
            int(r["seed"]),
            int(r["steps"]),
            r["status"],
            r["spec_hash"],
            r["commit"],
            float(r["wall_h"]),
            r["cpu"],
        )

    return read_table(path, RUN_FIELDS, "a runs", make)


def export_runs(db: ResultsDB, folder: str | Path, env: str, include_unfinished: bool = True) -> Path:
    """Write (or update) FOLDER/ENV_runs.csv from a results store, keeping the runs it no longer has."""
    path = runs_path(folder, env)
    new = [r for r in runs_from_db(db, env) if include_unfinished or r.status == "finished"]
    merged = {r.key: r for r in read_runs(path)} | {r.key: r for r in new}
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(RUN_FIELDS)
        writer.writerows(merged[k] for k in sorted(merged))
    return path


def committed_runs(folder: str | Path, env: str) -> dict[tuple[str, int, int], RunRecord]:
    """The finished runs of FOLDER/ENV_runs.csv whose final evaluation (bsn and SB3 runs both evaluate
    at their last step) is in FOLDER/ENV_evaluations.csv, by (algo, seed, steps)."""
    records = [r for r in read_runs(runs_path(folder, env)) if r.status == "finished"]
    if not records:
        return {}
    evaluated = {e.key for e in read(csv_path(folder, env))} if csv_path(folder, env).exists() else set()
    return {r.key: r for r in records if r.key in evaluated}
