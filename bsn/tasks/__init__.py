"""Environments built from a robot's model file: `robot: {urdf: a1.urdf, task: walk}`.

- `model`: the MuJoCo model of a task (MjSpec: URDF import, floor, light, free joint, motors)
- `env`: the Gymnasium MujocoEnv the tasks share
- `walk`: move forward and stay upright (after Ant-v5)
- `reach`: bring the end effector to a random target (after Reacher-v5)

Importing this package registers `bsn/Walk-v0` and `bsn/Reach-v0` with Gymnasium:
`gymnasium.make("bsn/Walk-v0", model="a1.urdf", forward_weight=2.0)`, or without importing
bsn first, `gymnasium.make("bsn.tasks:bsn/Walk-v0", model=...)`. Task parameters are keyword
arguments (bsn.spec.tasks lists them); `max_episode_steps` goes to gymnasium.make.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

from bsn.spec.tasks import ReachTask, WalkTask

ENV_IDS = {"walk": "bsn/Walk-v0", "reach": "bsn/Reach-v0"}
_ENTRY_POINTS = {"walk": "bsn.tasks.walk:WalkEnv", "reach": "bsn.tasks.reach:ReachEnv"}
_STEPS = {
    "walk": WalkTask.model_fields["max_episode_steps"].default,
    "reach": ReachTask.model_fields["max_episode_steps"].default,
}

for _name, _id in ENV_IDS.items():
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_ENTRY_POINTS[_name], max_episode_steps=_STEPS[_name])


def make_task_env(
    path: str | Path, task: WalkTask | ReachTask, kind: str | None = None, render_mode: str | None = None
) -> gym.Env:
    """The task's environment through gymnasium.make (with its TimeLimit and checks)."""
    params = task.model_dump(exclude={"name", "max_episode_steps"})
    return gym.make(
        ENV_IDS[task.name],
        max_episode_steps=task.max_episode_steps,
        model=str(path),
        kind=kind,
        render_mode=render_mode,
        **params,
    )
