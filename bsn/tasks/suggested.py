"""The walk task `bsn suggest --task walk` writes for a robot: residual RL on walk's trot generator where
the generator alone keeps the robot up, walk's plain PD targets otherwise.

Why the residual trot: on Go1 from a bare description file, plain PD targets (+-0.25 rad around the
standing pose) learnt to stand at best (about 1,000, under a metre in 50 s, every probe in
examples/new_robot/README.md); the trot generator with a stride walks by itself (zero action: 9.2 m in
50 s) and a policy that adds at most 0.1 rad to it, acting from its first step, walked 18-19 m by 100k
steps on both seeds measured. Uniform-random warm-up actions break the generator's gait (Go1 falls in
174 steps at +-0.1 rad, Spot in 41, where zero action stays up for all 1,000: examples/new_robot/public/
zero_action.py --uniform), so the suggestion also sets train.random_steps to 0: the first policy's own
noise is small (its log-std starts at -1.5, about +-0.02 rad here).
A biped falls with a trot under it (Berkeley Humanoid in 12 steps), so the generator is tried first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bsn.errors import RobotModelError
from bsn.spec.tasks import WalkTask
from bsn.tasks.model import TaskModel, build

RESIDUAL_TROT = {"gait": "trot", "gait_stride": 0.3, "action_scale": 0.1}
RESIDUAL_TRAIN = {"random_steps": 0}
TRIAL_SECONDS = 20.0  # the generator alone must keep the robot up this long (400 of walk's 0.05 s steps)


@dataclass
class WalkChoice:
    """What to write: walk's parameters beside its name, train fields, and why, as comment lines."""

    built: TaskModel  # the task model of that choice (for bsn.tasks.model.actuation_notes)
    task: dict = field(default_factory=dict)
    train: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def suggested_walk(path: str | Path, kind: str | None = None) -> WalkChoice:
    """The residual trot where it is built and its generator alone stands for TRIAL_SECONDS, else plain walk."""
    from bsn.tasks.walk import WalkEnv  # the env module imports this package's model at import time

    try:
        env = WalkEnv(str(path), kind, **RESIDUAL_TROT)
    except RobotModelError as exc:
        reason = str(exc).removeprefix(f"{Path(path).resolve()}: ").removeprefix("task.gait: ")
        # From the standing search: the poses stood, the gait could not run from any; keep the last reason.
        reason = reason.rpartition("stands, but ")[2].partition(". Give task.default_pose")[0] or reason
        plain = build(path, WalkTask(), kind)  # raises for a robot that cannot stand at all
        return WalkChoice(plain, notes=[f"gait: none (the trot generator cannot run here: {reason})"])
    try:
        steps, forward = _trial(env)
    finally:
        env.close()
    if steps * env.dt < TRIAL_SECONDS:
        seconds = steps * env.dt
        return WalkChoice(
            build(path, WalkTask(), kind),
            notes=[f"gait: none (with the trot generator at zero action the robot falls after {seconds:.2g} s)"],
        )
    return WalkChoice(
        build(path, WalkTask(**RESIDUAL_TROT), kind),  # as the env's, but named by the path as given
        task=dict(RESIDUAL_TROT),
        train=dict(RESIDUAL_TRAIN),
        notes=[
            f"gait: trot, the policy as a residual on it: the generator alone (zero action) stays up and walks "
            f"{forward:.2g} m in {TRIAL_SECONDS:g} s; actions move its set points by at most "
            f"{RESIDUAL_TROT['action_scale']} rad, and random_steps: 0 (uniform-random warm-up actions break "
            "its gait). For plain PD targets instead: task: walk, and drop the train line",
        ],
    )


def _trial(env) -> tuple[int, float]:
    """Steps the robot stays healthy at zero action (up to TRIAL_SECONDS), and how far forward (+x) it went."""
    _, info = env.reset(seed=0)
    trial_steps = round(TRIAL_SECONDS / env.dt)
    start = info["x_position"]
    zero = np.asarray(env._centre, dtype=np.float64)
    for step in range(trial_steps):
        _, _, terminated, _, info = env.step(zero)
        if terminated:
            return step + 1, info["x_position"] - start
    return trial_steps, info["x_position"] - start
