"""Atomic checkpoint files loaded without unpickling arbitrary objects."""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path

import torch

from bsn.errors import BsnError

PATTERN = "ckpt_*.pt"


class CheckpointError(BsnError):
    pass


def save_atomic(state: dict, path: Path) -> Path:
    """Write to a temporary file in the same folder, fsync, then rename over `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def load(path: Path) -> dict:
    """torch.load with weights_only=True; any damage becomes a CheckpointError naming the file."""
    path = Path(path)
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: checkpoint not found") from None
    except (RuntimeError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile, ValueError, OSError) as exc:
        raise CheckpointError(f"{path}: checkpoint is truncated or corrupt ({type(exc).__name__}: {exc})") from None


def checkpoints(folder: Path) -> list[Path]:
    """Checkpoints in a folder, oldest first (names carry zero-padded step counts)."""
    return sorted(Path(folder).glob(PATTERN))


def step_of(path: Path) -> int:
    """The environment step a checkpoint file was written at (from its name)."""
    return int(Path(path).stem.split("_")[1])


def path_for(folder: Path, step: int) -> Path:
    return Path(folder) / f"ckpt_{step:010d}.pt"


def prune(folder: Path, keep: int = 2) -> None:
    """Keep the newest `keep` checkpoints, so one good file survives a damaged newest one."""
    for old in checkpoints(folder)[:-keep]:
        old.unlink(missing_ok=True)
