"""The run directory: what a training run writes, and how it is read back.

RUN/
  spec.yaml          the spec as written (when it came from a file)
  config.json        resolved spec (all train values), seed, steps, threads
  versions.json      python, torch, gymnasium, mujoco, bsn versions
  metrics.csv        training metrics every `log_every` steps (names: docs in README)
  evaluations.csv    step, mean and std of the deterministic evaluation, every return
  tb/                TensorBoard events
  checkpoints/       ckpt_<step>.pt, the newest two kept
  curve.png          evaluation return against environment steps
"""

from __future__ import annotations

import csv
import json
import platform
from importlib import metadata
from pathlib import Path

CONFIG = "config.json"
METRICS = "metrics.csv"
EVALUATIONS = "evaluations.csv"


def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in ("bsn", "torch", "gymnasium", "mujoco", "numpy", "stable-baselines3"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return versions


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

    def truncate_after(self, step: int) -> None:
        """Drop rows logged after `step` (they came after the checkpoint we resume from)."""
        if not self.path.exists():
            return
        rows = read_csv(self.path)
        kept = [r for r in rows if int(float(r["step"])) <= step]
        with open(self.path, "w", newline="") as f:
            writer = csv.DictWriter(f, self.fields or list(rows[0]) if rows else [])
            writer.writeheader()
            writer.writerows(kept)


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def write_json(path: Path, data: dict) -> None:
    Path(path).write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text())
