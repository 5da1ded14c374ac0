"""The walk task `bsn suggest --task walk` writes for a robot: residual RL on walk's trot generator where
the generator alone keeps the robot up, walk's plain PD targets otherwise.

Why the residual trot: on Go1 from a bare description file, plain PD targets (+-0.25 rad around the
standing pose) learnt to stand at best (about 1,000, under a metre in 50 s, every probe in
examples/new_robot/README.md); the trot generator with a stride walks by itself (zero action: 9.2 m in
50 s) and a policy that adds at most 0.1 rad to it, acting from its first step, walked 18-19 m per
episode at 100k steps on two of three seeds (the third 1.8 m; Go1's suggested 9-tactic BSN 21.6 m, one
seed). Spot's critic diverged on it (one seed): not a solved problem, the best start bsn has. Uniform-random warm-up actions break the generator's gait (Go1 falls in
174 steps at +-0.1 rad, Spot in 41, where zero action stays up for all 1,000: examples/new_robot/public/
zero_action.py --uniform), so the suggestion also sets train.random_steps to 0: the first policy's own
noise is small (its log-std starts at -1.5, about +-0.02 rad here).
A biped falls with a trot under it (the Berkeley Humanoid after 0.45 s in `bsn suggest`'s trial), so the generator is tried first:
it must keep the robot up and carry it forward (+x, the direction walk pays) by itself. It is also run
under exploration-sized Gaussian actions; a gait that noise topples or mostly cancels (Spot's) is kept,
since plain PD targets have done no better, but the spec says it is fragile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bsn.errors import RobotModelError
from bsn.spec.tasks import WalkTask
from bsn.tasks.model import TaskModel, build

RESIDUAL_TROT = {"gait": "trot", "gait_stride": 0.3, "action_scale": 0.1}
RESIDUAL_TRAIN = {"random_steps": 0}
TRIAL_SECONDS = 20.0  # the generator alone must keep the robot up this long (400 of walk's 0.05 s steps)
TRIAL_EPISODES = 3  # from this many reset seeds (the reset noise differs)
# A young policy's exploration, in [-1, 1] action units: a squashed Gaussian of std about 0.2 (+-0.02 rad
# at action_scale 0.1). A gait it topples, or whose travel it mostly cancels, is a fragile prior: Spot's
# (0.3 m in 50 s under it, 2.3 m at zero action; Go1's 6.9 against 9.0 m) is the one whose residual
# policy's critic diverged.
TRIAL_NOISE = 0.2


@dataclass
class WalkChoice:
    """What to write: walk's parameters beside its name, train fields, and why, as comment lines."""

    built: TaskModel  # the task model of that choice (for bsn.tasks.model.actuation_notes)
    task: dict = field(default_factory=dict)
    train: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def suggested_walk(path: str | Path, kind: str | None = None) -> WalkChoice:
    """The residual trot where it is built and its generator alone keeps the robot up for TRIAL_SECONDS
    and moves it forward, on each of TRIAL_EPISODES reset seeds; else plain walk, with the reason."""
    from bsn.tasks.walk import WalkEnv  # the env module imports this package's model at import time

    try:
        env = WalkEnv(str(path), kind, **RESIDUAL_TROT)
    except RobotModelError as exc:
        return _plain(path, kind, f"the trot generator cannot run here: {_last_reason(str(exc), path)}")
    try:
        trials = [_trial(env, seed) for seed in range(TRIAL_EPISODES)]
        fallen = [seconds for seconds, _, stood in trials if not stood]
        forward = min(distance for _, distance, _ in trials)
        if fallen or forward <= 0:
            noisy = []
        else:  # only for a gait that is kept
            noisy = [_trial(env, seed, TRIAL_NOISE) for seed in range(TRIAL_EPISODES)]
    finally:
        env.close()
    if fallen:
        return _plain(path, kind, f"with the trot generator at zero action the robot falls after {min(fallen):.2g} s")
    if forward <= 0:
        return _plain(path, kind, f"the trot generator alone moves the robot {forward:.1f} m in {TRIAL_SECONDS:g} s")
    return WalkChoice(
        build(path, WalkTask(**RESIDUAL_TROT), kind),  # as the env's, but named by the path as given
        task=dict(RESIDUAL_TROT),
        train=dict(RESIDUAL_TRAIN),
        notes=[
            f"gait: trot, the policy as a residual on it: the generator alone (zero action) stays up and walks "
            f"at least {forward:.1f} m in {TRIAL_SECONDS:g} s ({TRIAL_EPISODES} episodes); actions add at most "
            f"{RESIDUAL_TROT['action_scale']} rad to its set points, and random_steps: 0 (uniform-random warm-up "
            "actions break its gait). For plain PD targets instead: task: walk and no train line (bsn then finds "
            "its own standing pose, and targets +- 0.25 rad)",
            *_fragility(trials, noisy),
        ],
    )


def _fragility(trials: list[tuple[float, float, bool]], noisy: list[tuple[float, float, bool]]) -> list[str]:
    """A warning line where exploration-sized noise topples the generator's gait or takes more than half of
    its mean travel away; nothing where the gait bears it."""
    walked = float(np.mean([distance for _, distance, _ in trials]))
    fallen = [seconds for seconds, _, stood in noisy if not stood]
    noisy_walked = float(np.mean([distance for _, distance, _ in noisy]))
    if not fallen and noisy_walked >= walked / 2:
        return []
    what = (
        f"falls after {min(fallen):.2g} s in {len(fallen)} of {len(noisy)} episodes"
        if fallen
        else f"moves {noisy_walked:.2g} m on average against {walked:.2g} m at zero action"
    )
    return [
        f"warning: a fragile gait: under Gaussian actions of std {TRIAL_NOISE} (a young policy's exploration) "
        f"the robot {what}; on such a gait (Spot's) a residual policy ended standing at 100k steps, its critic "
        "diverging (examples/new_robot/README.md in bsn's repository)"
    ]


def _plain(path: str | Path, kind: str | None, why: str) -> WalkChoice:
    """Plain walk (raises for a robot that cannot stand at all), saying why the trot was not chosen."""
    return WalkChoice(build(path, WalkTask(), kind), notes=[f"gait: none ({why})"])


def _last_reason(message: str, path: str | Path) -> str:
    """One reason from a gait error: the standing search lists every pose it tried ('pose [...] stands, but
    REASON', or how it fell); the last pose that stood says why the gait could not run."""
    message = message.removeprefix(f"{Path(path).resolve()}: ").removeprefix("task.gait: ")
    refusals = [part.rpartition("stands, but ")[2] for part in message.split("; ") if "stands, but " in part]
    return refusals[-1].partition(". Give task.default_pose")[0] if refusals else message


def _trial(env, seed: int, noise: float = 0.0) -> tuple[float, float, bool]:
    """Zero action (plus Gaussian noise of std `noise` in [-1, 1] action units, clipped into the action
    space) from the reset of `seed` for TRIAL_SECONDS: seconds the robot stayed healthy, how far forward
    (+x, walk's reward direction) it went, and whether it stayed up for all of it."""
    _, info = env.reset(seed=seed)
    start = info["x_position"]
    zero = np.asarray(env._centre, dtype=np.float64)
    half_width = (env.action_space.high - env.action_space.low) / 2
    rng = np.random.default_rng(seed)
    steps = math.ceil(TRIAL_SECONDS / env.dt - 1e-9)
    for step in range(steps):
        action = zero
        if noise:
            action = np.clip(
                zero + half_width * rng.normal(0.0, noise, zero.shape), env.action_space.low, env.action_space.high
            )
        _, _, terminated, _, info = env.step(action)
        if terminated:
            return (step + 1) * env.dt, info["x_position"] - start, False
    return steps * env.dt, info["x_position"] - start, True
