"""The run directory: what a training run writes, and how it is read back.

RUN/
  spec.yaml          the spec as written (when it came from a file)
  config.json        resolved spec (all train values), seed, steps, threads, and the runtime that ran
                     (device, compiled or eager, precision, CPU model and capability); for a task
                     env, `task_derived`: what it computed from the model (forward weight, servo gains,
                     standing pose), which resume checks
  versions.json      python, torch, gymnasium, mujoco, bsn versions, and the git commit of the bsn source
  metrics.csv        training metrics every `log_every` steps (names: docs in README)
  evaluations.csv    step, mean and std of the deterministic evaluation, every return
  tb/                TensorBoard events
  checkpoints/       ckpt_<step>.pt, the newest two kept
  curve.png          evaluation return against environment steps
"""

from __future__ import annotations

import csv
import json
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bsn.errors import BsnError

if TYPE_CHECKING:
    from bsn.spec.models import Spec

CONFIG = "config.json"
METRICS = "metrics.csv"
EVALUATIONS = "evaluations.csv"
# Train fields that say how a run ran, not what it learnt with (bsn train's options; how it computed):
# setting them does not make it a different configuration.
RUN_OPTIONS = frozenset(
    {
        "total_steps",
        "eval_every",
        "eval_episodes",
        "checkpoint_every",
        "log_every",
        "save_buffer",
        "device",
        "precision",
        "compile",
    }
)


class RunError(BsnError):
    """A folder is not a (complete) run directory."""


class RunDir:
    """One run directory: where each of its files lives, and how the run is read back."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def __fspath__(self) -> str:
        return str(self.path)

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    spec_yaml = property(lambda self: self.path / "spec.yaml")
    config_file = property(lambda self: self.path / CONFIG)
    versions_file = property(lambda self: self.path / "versions.json")
    metrics_file = property(lambda self: self.path / METRICS)
    evaluations_file = property(lambda self: self.path / EVALUATIONS)
    checkpoint_dir = property(lambda self: self.path / "checkpoints")
    tensorboard_dir = property(lambda self: self.path / "tb")
    curve_file = property(lambda self: self.path / "curve.png")

    def exists(self) -> bool:
        """Does it hold a run (a config.json)?"""
        return self.config_file.is_file()

    def config(self) -> dict:
        if not self.exists():
            raise RunError(f"{self.path}: not a run directory (no {CONFIG})")
        try:
            config = read_json(self.config_file)
        except ValueError as exc:  # a file cut off or edited by hand: json.JSONDecodeError
            raise RunError(f"{self.config_file}: not JSON ({exc})") from None
        if not isinstance(config, dict):
            raise RunError(f"{self.config_file}: not a run's config (a JSON object)")
        return config

    def create(self, spec_text: str | None, config: dict) -> None:
        """A new run's files besides its logs: the spec as written (when it came from a file),
        config.json and versions.json (the packages and the source commit it ran with)."""
        self.path.mkdir(parents=True, exist_ok=True)
        if spec_text is not None:
            self.spec_yaml.write_text(spec_text)
        self.write_config(config)
        write_json(self.versions_file, package_versions())

    def write_config(self, config: dict) -> None:
        write_json(self.config_file, config)

    def spec(self) -> tuple[Spec, dict]:
        """The spec the run was trained with (all train values resolved), and its config.json."""
        from bsn.spec.models import Spec, as_it_ran

        config = self.config()
        spec = Spec.model_validate({**config["spec"], "train": as_it_ran(config["spec"]["train"])})
        spec._path = Path(config["spec_dir"]) / "spec.yaml"  # relative robot paths resolve as they did
        return spec, config

    def overridden(self) -> dict[str, tuple[Any, Any]]:
        """Train fields the run changed from its spec file (`bsn train --set`): {field: (file's, run's)}.
        RUN_OPTIONS (steps, evaluation and checkpoint intervals, device, precision) do not count. A run
        with no spec.yaml (trained from a Spec object) has its recorded `--set` changes, the file's side
        None. The file is read as the run's code read it: a field added since that the run has no value
        for takes its old value (an old spec naming no algorithm was SAC). SpecError where the file no
        longer validates."""
        from bsn.spec.models import _FIELDS_ADDED_LATER, as_it_ran, spec_from_data
        from bsn.spec.yaml_source import load_yaml

        config = self.config()
        if not self.spec_yaml.is_file():
            changes = config.get("overrides") or {}
            return {key: (None, value) for key, value in sorted(changes.items()) if key not in RUN_OPTIONS}
        recorded = config["spec"]["train"]
        data, source = load_yaml(self.spec_yaml)
        if isinstance(data, dict) and isinstance(data.get("train") or {}, dict):
            missing = {key: value for key, value in _FIELDS_ADDED_LATER.items() if key not in recorded}
            data["train"] = {**missing, **(data.get("train") or {})}
        written = spec_from_data(data, source, self.spec_yaml.resolve()).train.model_dump(mode="json")
        ran = as_it_ran(recorded)
        return {
            key: (written[key], ran[key])
            for key in sorted(set(written) & set(ran) - RUN_OPTIONS)
            if written[key] != ran[key]
        }

    def checkpoints(self) -> list[Path]:
        """Checkpoint files, oldest first."""
        from bsn.storage import checkpoint

        return checkpoint.checkpoints(self.checkpoint_dir)

    def newest_checkpoint(self) -> Path:
        found = self.checkpoints()
        if not found:
            raise RunError(f"{self.path}: no checkpoint")
        return found[-1]

    def evaluations(self) -> list[dict]:
        """evaluations.csv as records {"step", "mean", "std", "returns"}, with "forward" (metres per
        episode) where the run measured it."""
        if not self.evaluations_file.is_file():
            return []
        records = []
        for r in read_csv(self.evaluations_file):
            record = {
                "step": int(float(r["step"])),
                "mean": float(r["mean_return"]),
                "std": float(r["std_return"]),
                "returns": [float(x) for x in r["returns"].split()],
            }
            if r.get("forward"):
                record["forward"] = [float(x) for x in r["forward"].split()]
            records.append(record)
        return records


def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in ("bsn", "torch", "gymnasium", "mujoco", "numpy", "stable-baselines3"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    versions["commit"] = source_commit()
    return versions


SOURCE_ROOT = Path(__file__).resolve().parents[2]  # the folder holding the bsn package


def source_commit(root: Path = SOURCE_ROOT) -> str:
    """`git rev-parse --short HEAD` of the bsn source tree, with "-dirty" when tracked files differ
    from it; "unknown" when bsn is not run from its own git checkout (an installed wheel, or a
    site-packages that happens to sit inside some other repository)."""

    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
        if done.returncode:
            raise OSError(done.stderr)
        return done.stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != Path(root).resolve():
            return "unknown"
        commit = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):  # no git, not a checkout, no commit yet
        return "unknown"
    return f"{commit}-dirty" if dirty else commit


class CsvLog:
    """Append-only CSV with a header fixed by the first row; truncatable on resume."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.fields: list[str] | None = None
        if self.path.exists():
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), None)
            self.fields = header or None

    def write(self, row: dict, fields: list[str] | None = None) -> None:
        """Append a row; the first write fixes the header (`fields`, or the row's keys). Missing
        columns are left empty; a name that is not a column raises ValueError."""
        if self.fields is None:
            self.fields = list(fields or row)
            with open(self.path, "w", newline="") as f:
                csv.writer(f).writerow(self.fields)
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, self.fields).writerow(row)  # an unknown name is an error, never a dropped column

    def last_step(self) -> int | None:
        """The step of the last row logged, None if there is none."""
        rows = read_csv(self.path) if self.path.exists() else []
        return int(float(rows[-1]["step"])) if rows else None

    def truncate_after(self, step: int) -> None:
        """Drop rows logged after `step` (they came after the checkpoint we resume from)."""
        if not self.path.exists():
            return
        rows = read_csv(self.path)
        fields = self.fields or (list(rows[0]) if rows else None)
        if fields is None:  # an empty file: nothing to drop, and no header to keep
            return
        kept = [r for r in rows if int(float(r["step"])) <= step]
        partial = self.path.with_name(self.path.name + ".tmp")  # replaced whole: a stop here loses no row
        with open(partial, "w", newline="") as f:
            writer = csv.DictWriter(f, fields)
            writer.writeheader()
            writer.writerows(kept)
        os.replace(partial, self.path)


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def write_json(path: Path, data: dict) -> None:
    """Written whole or not at all (a resumed run rewrites config.json; a stop then must not empty it)."""
    partial = Path(path).with_name(Path(path).name + ".tmp")
    partial.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")
    os.replace(partial, path)


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text())
