"""Gymnasium environments for training: creation from a spec, and exact snapshots for resume."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from bsn.errors import BsnError
from bsn.robots.gym_model import make_env
from bsn.spec.models import Spec


class EnvError(BsnError):
    pass


def make_training_env(spec: Spec) -> gym.Env:
    """The spec's env: a Gymnasium env, or the one bsn.tasks builds for a model file with a task."""
    if spec.robot.task is not None:
        from bsn.errors import RobotModelError
        from bsn.tasks import make_task_env

        kind = "urdf" if spec.robot.urdf is not None else "mjcf"
        try:
            return make_task_env(spec.resolve_path(spec.robot.urdf or spec.robot.mjcf), spec.robot.task, kind)
        except RobotModelError as exc:
            raise EnvError(str(exc)) from None
    if spec.robot.env is None:
        raise EnvError(
            "training needs a reward: give the robot a task (robot: {urdf: robot.urdf, task: walk}, "
            "or task: reach) or a Gymnasium environment (robot: {env: ...})"
        )
    env = make_env(spec.robot.env, spec.env_kwargs())
    space = env.observation_space
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        env.close()
        raise EnvError(f"{spec.robot.env}: observation space {space} is not a 1-D Box")
    return env


def observation_size(spec: Spec) -> int:
    """The length of the spec's env's observation vector (the env is made and closed)."""
    env = make_training_env(spec)
    try:
        return int(env.observation_space.shape[0])
    finally:
        env.close()


def _time_limit(env: gym.Env):
    while True:
        if isinstance(env, gym.wrappers.TimeLimit):
            return env
        if not hasattr(env, "env"):
            return None
        env = env.env


def snapshot(env: gym.Env) -> dict:
    """Everything needed to continue the current episode exactly (MuJoCo envs)."""
    state: dict = {"np_random": env.unwrapped.np_random.bit_generator.state}
    limit = _time_limit(env)
    if limit is not None:
        state["elapsed_steps"] = int(limit._elapsed_steps or 0)
    data, model = getattr(env.unwrapped, "data", None), getattr(env.unwrapped, "model", None)
    if data is not None and model is not None:
        import mujoco

        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        buf = np.empty(mujoco.mj_stateSize(model, spec), dtype=np.float64)
        mujoco.mj_getState(model, data, buf, spec)
        state["mujoco"] = torch.from_numpy(buf)
    episode_state = getattr(env.unwrapped, "episode_state", None)
    if callable(episode_state):  # what a task env keeps between steps besides the simulator (walk's feet clocks)
        state["task"] = episode_state()
    return state


def restore(env: gym.Env, state: dict) -> bool:
    """Put a freshly reset env back into a snapshot's state. False when it cannot be exact."""
    env.unwrapped.np_random.bit_generator.state = state["np_random"]
    limit = _time_limit(env)
    if limit is not None and "elapsed_steps" in state:
        limit._elapsed_steps = state["elapsed_steps"]
    if "mujoco" not in state:
        return False
    import mujoco

    model, data = env.unwrapped.model, env.unwrapped.data
    mujoco.mj_setState(model, data, state["mujoco"].numpy(), mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(model, data)
    if "task" in state:
        env.unwrapped.load_episode_state(state["task"])
    return True
