"""reach: bring the end effector to a random target within the arm's reach; the base is fixed.

Modelled on Gymnasium's Reacher-v5 for any arm: reward = -distance_weight * |end effector -
target| - ctrl_cost_weight * sum(action^2); no termination (episodes end at the time limit).
The observation is the joint positions and velocities, the target and the vector from the
target to the end effector (Reacher-v5 gives cos/sin of its two angles instead of the angles,
which a general arm with prismatic or limited joints does not need).
The target is where the end effector is in a random joint configuration (each joint of the
chain uniform within its limits, +-pi where it has none), so every target can be reached;
configurations that put it under the floor are drawn again. The end effector is the last body
of the longest chain (or `end_effector`), at `end_effector_offset` in its frame.
"""

from __future__ import annotations

import mujoco
import numpy as np

from bsn.tasks.env import TaskEnv


class ReachEnv(TaskEnv):
    task_name = "reach"

    def _end_effector(self) -> np.ndarray:
        return self.data.site_xpos[self.built.end_effector]

    def _target(self) -> np.ndarray:
        return self.data.mocap_pos[self.built.target]

    def step(self, action):
        stable = self.simulate(action)  # diverged: MuJoCo reset the arm; the episode ends there
        mujoco.mj_kinematics(self.model, self.data)  # the end effector where the step left it
        distance = float(np.linalg.norm(self._end_effector() - self._target()))
        ctrl = self.control_cost(action)
        reward = -self.params.distance_weight * distance - ctrl
        info = {
            "distance": distance,
            "is_success": distance <= self.params.success_radius,
            "reward_dist": -self.params.distance_weight * distance,
            "reward_ctrl": -ctrl,
        }
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, not stable, False, info

    def sample_target(self) -> np.ndarray:
        """A reachable point: the end effector's position in a random configuration of its chain."""
        m, scratch = self.model, mujoco.MjData(self.model)
        chain = self.built.chain
        limited = m.jnt_limited[chain].astype(bool)
        low = np.where(limited, m.jnt_range[chain, 0], -np.pi)
        high = np.where(limited, m.jnt_range[chain, 1], np.pi)
        point = None
        for _ in range(20):
            scratch.qpos[:] = self.built.start_qpos
            scratch.qpos[m.jnt_qposadr[chain]] = self.np_random.uniform(low, high)
            mujoco.mj_kinematics(m, scratch)
            point = scratch.site_xpos[self.built.end_effector].copy()
            if point[2] >= self.built.floor_z + 0.02:
                break
        return point

    def reset_model(self):
        qpos = self._noisy_start()
        self.data.mocap_pos[self.built.target] = self.sample_target()
        self.set_state(qpos, np.zeros(self.model.nv))
        return self._get_obs()

    def _get_obs(self) -> np.ndarray:
        target = self._target()
        return np.concatenate([self.data.qpos, self.data.qvel, target, self._end_effector() - target]).astype(
            np.float64
        )
