"""How far each evaluation episode went: the forward distances of walk runs, committed beside the returns.

A walk return mixes staying up, moving and the control cost, so it cannot say whether a robot walked
(a Go1 that stands still earns 900 of a walking one's 1,000). Every `bsn train` evaluation of an env
that reports the base's `x_position` also records each episode's forward distance (bsn.training.evaluation;
the SB3 baselines and `bsn eval` keep returns only), and
`bsn results export RUN_DIRS --env NAME` keeps them in git as OUT/NAME_forward.csv, one row per
(algo, seed, step):

    algo, seed, step, mean_forward, forward, commit

`forward` holds every episode's distance in metres (x at the end minus x at the reset, space-separated,
3 decimals), in the order of the evaluations' `returns`.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from bsn.storage.run_dir import RunDir, read_json
from bsn.study.evaluations import labelled_runs, read_table, write_replacing_runs

FIELDS = ("algo", "seed", "step", "mean_forward", "forward", "commit")
SUFFIX = "_forward.csv"


class ForwardRow(NamedTuple):
    algo: str
    seed: int
    step: int
    forward: tuple[float, ...]  # metres, one per evaluation episode
    commit: str

    @property
    def key(self) -> tuple[str, int, int]:
        return self.algo, self.seed, self.step

    @property
    def mean(self) -> float:
        return float(np.mean(self.forward))


def csv_path(folder: str | Path, env: str) -> Path:
    return Path(folder) / f"{env}{SUFFIX}"


def from_run_dirs(run_dirs: Iterable[str | Path]) -> list[ForwardRow]:
    """The measured distances of `bsn train` run directories (algo = the label or the spec's name, as
    evaluations.labelled_runs reads them); a run, or an evaluation, that measured none has no rows."""
    rows = []
    for algo, path, config in labelled_runs(run_dirs):
        run = RunDir(path)
        versions = read_json(run.versions_file) if run.versions_file.is_file() else {}
        for e in run.evaluations():
            if "forward" in e:
                rows.append(
                    ForwardRow(
                        algo,
                        int(config["seed"]),
                        e["step"],
                        tuple(e["forward"]),
                        versions.get("commit", "unknown"),
                    )
                )
    return sorted(rows, key=lambda r: r.key)


def read(path: str | Path) -> list[ForwardRow]:
    def make(r: dict) -> ForwardRow:
        distances = tuple(float(x) for x in r["forward"].split())
        if not distances:
            raise ValueError("no distance in the forward cell")
        return ForwardRow(r["algo"], int(r["seed"]), int(r["step"]), distances, r["commit"])

    return read_table(Path(path), FIELDS, "a forward-distance", make)


def export(rows: Iterable[ForwardRow], folder: str | Path, env: str) -> tuple[Path, int]:
    """Write (or update) FOLDER/ENV_forward.csv: each (algo, seed) in `rows` replaces that run's rows as a
    whole, the file's other runs are kept. Returns (path, rows in the file); no file when there are none."""
    path = csv_path(folder, env)
    old = read(path) if path.exists() else []
    written = write_replacing_runs(
        path,
        FIELDS,
        old,
        list(rows),
        lambda r: (r.algo, r.seed, r.step, f"{r.mean:.3f}", " ".join(f"{x:.3f}" for x in r.forward), r.commit),
    )
    return path, written
