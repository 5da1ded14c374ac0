"""What the walk and reach environments share: a Gymnasium MujocoEnv over a built task model.

Subclassing Gymnasium's MujocoEnv gives the conventions of its MuJoCo envs (`dt`, `frame_skip`,
`set_state`, offscreen `render_mode="rgb_array"`, `model` and `data` for bsn's exact-resume
snapshots); the model comes from `bsn.tasks.model.build` instead of an XML file.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv
from gymnasium.spaces import Box

from bsn.spec.tasks import task_params
from bsn.tasks.model import CAMERA, MOVING_JOINTS, TaskModel, build, divergences


class TaskEnv(MujocoEnv, utils.EzPickle):
    """A robot model file and a task's parameters (see bsn.spec.tasks) as a Gymnasium env."""

    metadata = {"render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"]}
    task_name = ""

    def __init__(
        self,
        model: str,
        kind: str | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        **params,
    ):
        utils.EzPickle.__init__(self, model, kind, render_mode, width, height, **params)
        self.params = task_params({**params, "name": self.task_name})
        path = Path(model).expanduser().resolve()
        self.built: TaskModel = build(path, self.params, kind)
        frame_skip = max(1, round(self.params.control_dt / self.built.model.opt.timestep))
        MujocoEnv.__init__(
            self,
            str(path),
            frame_skip,
            observation_space=None,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=CAMERA,
        )
        self.metadata = {**type(self).metadata, "render_fps": int(round(1.0 / self.dt))}
        low, high = self.model.actuator_ctrlrange.T
        self._centre, self._half_range = (high + low) / 2, (high - low) / 2
        # Joint angles get the reset noise; free and ball joints keep their start pose.
        hinges = [j for j in range(self.model.njnt) if int(self.model.jnt_type[j]) in MOVING_JOINTS]
        self._noisy_qpos = self.model.jnt_qposadr[hinges]
        limited = self.model.jnt_limited[hinges].astype(bool)
        ranges = self.model.jnt_range[hinges]
        self._qpos_low = np.where(limited, ranges[:, 0], -np.inf)
        self._qpos_high = np.where(limited, ranges[:, 1], np.inf)
        self.init_qpos = self.built.start_qpos.copy()  # Gymnasium's name for the start pose (reset uses bsn's own)
        self._prepare()
        self.observation_space = Box(-np.inf, np.inf, shape=self._get_obs().shape, dtype=np.float64)

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = self.built.model
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def simulate(self, action: np.ndarray) -> bool:
        """One control step; False when MuJoCo's simulation diverged in it. MuJoCo then resets the
        data to qpos0 (the file's reference pose), which could otherwise look like a healthy robot that
        has jumped: a reward to exploit."""
        before = divergences(self.data)
        self.do_simulation(action, self.frame_skip)
        return divergences(self.data) == before

    def control_cost(self, action: np.ndarray) -> float:
        """ctrl_cost_weight times the squared actions, each scaled to [-1, 1] over its control range."""
        scaled = (np.asarray(action, dtype=np.float64) - self._centre) / self._half_range
        return self.params.ctrl_cost_weight * float(np.sum(np.square(scaled)))

    def _noisy_start(self) -> np.ndarray:
        """The start pose with every joint angle moved uniformly within +-reset_noise (inside its range)."""
        qpos = self.built.start_qpos.copy()
        noise = self.params.reset_noise
        moved = qpos[self._noisy_qpos] + self.np_random.uniform(-noise, noise, size=len(self._noisy_qpos))
        qpos[self._noisy_qpos] = np.clip(moved, self._qpos_low, self._qpos_high)
        return qpos

    def _prepare(self) -> None:
        """What a task reads from its built model once, before the first observation."""

    def shifted_before_046f85e(self) -> bool:
        """Would bsn up to commit 046f85e have shifted this robot? It set model.qpos0 to the start pose, and
        MuJoCo measures hinges and slides from qpos0, so any start pose off the file's zero moved the robot."""
        return not np.allclose(self.built.start_qpos[self._noisy_qpos], self.model.qpos0[self._noisy_qpos], atol=1e-9)

    def derived(self) -> dict:
        """The values this env computed from the model where the task's parameters left them to bsn
        (config.json records them, so a resume can check that the code still derives the same)."""
        # joint_reference: joints are measured from the file's qpos0 (bsn before 046f85e moved it)
        return {"joint_reference": "file", "frame_skip": int(self.frame_skip)}

    def _get_obs(self) -> np.ndarray:
        raise NotImplementedError
