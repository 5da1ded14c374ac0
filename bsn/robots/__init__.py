"""Robot-model readers: MuJoCo (MJCF, Gymnasium envs) and URDF, behind one `load_robot`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bsn.robots.model import Actuator, Body, RobotModel

__all__ = ["Actuator", "Body", "RobotModel", "load_robot"]


def load_robot(
    *,
    env: str | None = None,
    kwargs: dict[str, Any] | None = None,
    mjcf: str | Path | None = None,
    urdf: str | Path | None = None,
) -> RobotModel:
    """Load exactly one of a Gymnasium env id, an MJCF path or a URDF path."""
    if env is not None:
        from bsn.robots.gym_model import load_env_robot

        return load_env_robot(env, kwargs)
    if mjcf is not None:
        from bsn.robots.mujoco_model import load_mjcf

        return load_mjcf(mjcf)
    if urdf is not None:
        from bsn.robots.urdf_model import load_urdf

        return load_urdf(urdf)
    raise ValueError("give one of env, mjcf or urdf")
