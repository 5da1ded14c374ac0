"""Read the robot behind a Gymnasium environment id."""

from __future__ import annotations

import difflib
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from bsn.errors import RobotModelError
from bsn.robots.model import Actuator, RobotModel
from bsn.robots.mujoco_model import robot_from_mjmodel


def close_env_ids(env_id: str, n: int = 3) -> list[str]:
    import gymnasium as gym

    return difflib.get_close_matches(env_id, list(gym.registry), n=n, cutoff=0.5)


def make_env(env_id: str, kwargs: dict[str, Any] | None = None, **extra):
    """gymnasium.make with errors turned into RobotModelError (with close ids)."""
    import gymnasium as gym

    if env_id not in gym.registry:
        close = close_env_ids(env_id)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise RobotModelError(f"unknown Gymnasium env id {env_id!r}{hint}")
    kwargs = dict(kwargs or {})
    try:
        return gym.make(env_id, **kwargs, **extra)
    except Exception as exc:  # envs raise anything: missing deps, bad kwargs, XML errors
        error = exc
    xml = kwargs.get("xml_file")
    if isinstance(xml, str) and "Error opening file" in str(error) and Path(xml).is_file():
        # A robot shipped without its meshes (mujoco_playground): structure and dynamics of the
        # joints survive; meshes become small spheres. Say so, since contacts change.
        from bsn.robots.mujoco_model import stripped_copy

        try:
            kwargs["xml_file"] = str(stripped_copy(xml))
            env = gym.make(env_id, **kwargs, **extra)
        except Exception as exc:
            raise RobotModelError(f"cannot create {env_id} with {xml}: {type(exc).__name__}: {exc}") from None
        warnings.warn(f"{xml}: asset files are missing; using a copy with mesh geoms replaced by spheres", stacklevel=2)
        return env
    raise RobotModelError(f"cannot create {env_id}: {type(error).__name__}: {error}") from None


def robot_from_env(env) -> RobotModel:
    """The MuJoCo model behind an env when there is one, else index-only actuators."""
    import gymnasium as gym

    space = env.action_space
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise RobotModelError(f"{env.spec.id if env.spec else env}: action space {space} is not a 1-D Box")
    low, high = np.asarray(space.low, dtype=float), np.asarray(space.high, dtype=float)
    source = env.spec.id if env.spec else type(env.unwrapped).__name__
    model = getattr(env.unwrapped, "model", None)
    try:
        import mujoco

        if isinstance(model, mujoco.MjModel) and model.nu == space.shape[0]:
            return robot_from_mjmodel(model, source, bounds=(low, high))
    except ImportError:  # pragma: no cover - mujoco is a dependency
        pass
    actuators = [
        Actuator(index=i, name="", target="", target_kind="", body=None, low=float(low[i]), high=float(high[i]))
        for i in range(space.shape[0])
    ]
    return RobotModel(source=source, actuators=actuators)


def load_env_robot(env_id: str, kwargs: dict[str, Any] | None = None) -> RobotModel:
    env = make_env(env_id, kwargs)
    try:
        robot = robot_from_env(env)
        xml = (kwargs or {}).get("xml_file")
        if xml:
            robot.source = f"{env_id} with {Path(str(xml)).name}"
        return robot
    finally:
        env.close()
