"""walk: move the base forward while staying upright, for any robot with a floating base.

Modelled on Gymnasium's Ant-v5 (and Humanoid-v5): reward = forward_weight * the base's +x
velocity (by default 1 per m/s, as Ant; 1 per standing height with PD servos, see below) + healthy_reward while healthy - ctrl_cost_weight * sum(action^2); the episode ends
when the robot is unhealthy; observation = qpos without the base's x and y, then qvel.
Where it differs, and why:
- healthy: the base's height above the floor within `healthy_z`, by default 0.5 to 2 times the
  standing height, since every robot stands at its own height (Ant's [0.2, 1.0] fits Ant only;
  Humanoid-v5's [1, 2] is 0.7 to 1.4 times its start height, Gymnasium's Go1 tutorial about 0.7
  to 2.7; a lower bound of 0.2-0.3 let a quadruped lie on its folded legs and count as
  healthy), and not flipped over (the base's tilt from its start orientation, `min_upright`);
  Ant checks the height alone and lets an upside-down Ant stay healthy.
- no contact cost and no contact forces in the observation (Ant-v5 has both, with weight 5e-4):
  they depend on the model's body count and scale and are left out for any robot.
- `target_speed` (optional): the forward term pays a band instead (`speed_band`, the run reward of A
  Walk in the Park, Smith, Kostrikov, Levine 2022): 1 between the target speed and twice it, linearly
  less outside, half for standing still.
- `air_time_weight` (optional, legged_gym's feet air time): a foot that lands pays weight x (its time in
  the air, capped at air_time[1], minus air_time[0]); standing still pays nothing, a stepping gait does.
  The feet are `feet` (body names or patterns), else the ends of the chains below the base
  (bsn.tasks.model.walk_feet).
- `gait: trot` (optional, PD servos only): a trot generator lifts the feet in diagonal pairs by moving the
  servos' set points, and the policy's actions add to it (bsn/tasks/gait.py).
- a control cost weight of 0.05, not Ant's 0.5 (which would cost a 12-motor robot more than its
  healthy reward), as Gymnasium's tutorial for a quadruped in Ant-v5 has it. A step is Ant's
  0.05 s, given as `control_dt` so that frame_skip follows the model's timestep.
- the control cost scales each action to [-1, 1] over its control range first (bsn's motors
  have range [-1, 1], so for them it is Ant's cost; an MJCF's position actuators are not
  penalised for their offset).
- a step in which MuJoCo's simulation diverges (it then resets the robot to qpos0, the file's pose)
  ends the episode with no forward or healthy reward.
- `actuation: position` (the default for a model without actuators, as legged_gym, Isaac Lab and
  MuJoCo Playground drive legs): each action is a joint target around the standing pose, tracked by
  a PD servo (bsn/tasks/model.py); the start pose is that standing pose, settled on the floor, and
  the observation is legged RL's: the base's height above the floor (1), gravity in the base frame
  (3, the orientation up to heading), the base's linear and angular velocity in the base frame
  (3 + 3), the joint angles minus the standing pose (n), the joint velocities (n), the last action
  (n, in [-1, 1]) and, with `gait: trot`, the gait's clock (2). With torque motors or the model's own actuators, Ant's layout below. The
  forward weight's default is then 1 per standing height (`default_forward_weight`), not Ant's 1
  per m/s: at 1 per m/s a 0.37 m quadruped earns a fraction of its healthy reward by walking, and
  Go1 learnt to stand still.
- the start pose is keyframe 0 or the zero pose, dropped so the lowest collision geom rests
  on the floor; the reset noise moves the joint angles (uniform, +-reset_noise) and the
  velocities (reset_noise * a standard normal, as Ant), not the base's position and
  orientation, and the robot is dropped again after the noise, so no foot starts in the floor.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from bsn.tasks.env import TaskEnv
from bsn.tasks.gait import TrotGenerator
from bsn.tasks.model import default_forward_weight, divergences, drop_onto_floor


def speed_band(velocity: float, target: float) -> float:
    """1 for a velocity in [target, 2 target], falling linearly to 0 at 2 x target outside it (A Walk in
    the Park's run reward, dm_control's `tolerance` with a linear sigmoid): standing still earns 0.5."""
    outside = max(target - velocity, velocity - 2.0 * target, 0.0)
    return max(0.0, 1.0 - outside / (2.0 * target))


class WalkEnv(TaskEnv):
    task_name = "walk"

    def _prepare(self) -> None:
        m = self.model
        self._free_joint = next(j for j in range(m.njnt) if m.jnt_bodyid[j] == self.built.base)
        self._base = int(m.jnt_qposadr[self._free_joint])  # qpos address of the base's free joint
        h = self.built.standing_height
        self.healthy_z = tuple(self.params.healthy_z or (0.5 * h, 2.0 * h))
        given = self.params.forward_weight
        if given is not None:
            self.forward_weight = float(given)
        else:  # a speed band pays at most 1 per step, as the healthy reward does
            self.forward_weight = 1.0 if self.params.target_speed is not None else default_forward_weight(self.built)
        self._feet = self.built.feet
        self._gait: TrotGenerator | None = self.built.gait
        if self._gait is not None:
            self._pose_bias = m.actuator_biasprm[:, 0].copy()  # kp x the standing pose: the set points' centre
            self._kp = -m.actuator_biasprm[:, 1].copy()
        self._foot_of_geom = {int(g): i for i, geoms in enumerate(self._feet) for g in geoms}
        self._robot_geoms = set(int(g) for g in self.built.robot_geoms)
        self._air_seconds = np.zeros(len(self._feet))
        self._touching_before = np.ones(len(self._feet), dtype=bool)
        # The base-frame direction that points up in the start pose: "upright" is measured from
        # there, whichever way the model's base frame is oriented.
        start = np.zeros(9)
        mujoco.mju_quat2Mat(start, self.built.start_qpos[self._base + 3 : self._base + 7])
        self._up_in_base = start.reshape(3, 3).T @ np.array([0.0, 0.0, 1.0])

    def derived(self) -> dict:
        values = {
            **super().derived(),
            "forward_weight": self.forward_weight,
            "healthy_z": [float(z) for z in self.healthy_z],
            "standing_height": float(self.built.standing_height),
        }
        if self.built.default_pose is not None:  # PD servos: torque = kp (target - q) - kv qdot
            values["stiffness"] = -float(self.model.actuator_biasprm[0, 1])
            values["damping"] = -float(self.model.actuator_biasprm[0, 2])
            values["default_pose"] = [float(a) for a in self.built.default_pose]
        return values

    def upright(self) -> float:
        """Cosine of the base's tilt from its start orientation (1 upright, -1 upside down)."""
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, self.data.qpos[self._base + 3 : self._base + 7])
        return float((rot.reshape(3, 3) @ self._up_in_base)[2])

    @property
    def is_healthy(self) -> bool:
        height = self.data.qpos[self._base + 2] - self.built.floor_z
        low, high = self.healthy_z
        finite = bool(np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all())
        return bool(finite and low <= height <= high and self.upright() >= self.params.min_upright)

    def simulate(self, action: np.ndarray) -> bool:
        """With a gait, each substep first moves the servos' set points to the generator's offsets at that
        time (the actuators' constant bias is kp x the set point), so the lift is smooth at any control rate."""
        if self._gait is None:
            return super().simulate(action)
        model, data = self.model, self.data
        before = divergences(data)
        data.ctrl[:] = action
        for _ in range(self.frame_skip):
            model.actuator_biasprm[:, 0] = self._pose_bias + self._kp * self._gait.offsets(data.time)
            mujoco.mj_step(model, data)
        mujoco.mj_rnePostConstraint(model, data)  # as Gymnasium's do_simulation leaves the data
        return divergences(data) == before

    def step(self, action):
        x_before, y_before = float(self.data.qpos[self._base]), float(self.data.qpos[self._base + 1])
        stable = self.simulate(action)
        # Diverged: MuJoCo put the robot back in the file's pose (qpos0); no forward reward for that jump, and the end.
        x_velocity = (float(self.data.qpos[self._base]) - x_before) / self.dt if stable else 0.0
        healthy = stable and self.is_healthy
        target = self.params.target_speed
        forward = self.forward_weight * (x_velocity if target is None else speed_band(x_velocity, target))
        survive = self.params.healthy_reward * healthy
        ctrl = self.control_cost(action)
        air = self._air_time_reward() if self.params.air_time_weight > 0 and stable else 0.0
        reward = forward + survive + air - ctrl
        terminated = not stable or ((not healthy) and self.params.terminate_when_unhealthy)
        # Diverged: the robot's last place is where it was before the step, not qpos0's.
        x_now = float(self.data.qpos[self._base]) if stable else x_before
        info = {
            "x_position": x_now,
            "y_position": float(self.data.qpos[self._base + 1]) if stable else y_before,
            "x_velocity": x_velocity,
            "reward_forward": forward,
            "reward_survive": survive,
            "reward_ctrl": -ctrl,
            "reward_air_time": air,
        }
        if self.render_mode == "human":
            self.render()
        # The time limit is gymnasium.make's TimeLimit wrapper (max_episode_steps), as for Ant.
        return self._get_obs(), reward, terminated, False, info

    def feet_in_contact(self) -> np.ndarray:
        """Which feet touch something that is not the robot (the floor), by the last substep's contacts."""
        touching = np.zeros(len(self._feet), dtype=bool)
        for contact in self.data.contact[: self.data.ncon]:
            for geom, other in ((contact.geom1, contact.geom2), (contact.geom2, contact.geom1)):
                foot = self._foot_of_geom.get(int(geom))
                if foot is not None and int(other) not in self._robot_geoms:
                    touching[foot] = True
        return touching

    def _air_time_reward(self) -> float:
        """air_time_weight x each landing foot's swing (capped) beyond the threshold; then the clocks advance.
        A foot counts as down in a step if it touched in that step or the one before (legged_gym's filter:
        a standing foot's contact flickers off for a substep now and then, which is no step)."""
        threshold, cap = self.params.air_time
        now = self.feet_in_contact()
        down = now | self._touching_before
        self._touching_before = now
        landed = down & (self._air_seconds > 0)
        air = self._air_seconds + self.dt  # this step counts: a foot up for n steps was in the air n x dt
        paid = float(np.sum(np.minimum(air[landed], cap) - threshold))
        self._air_seconds = np.where(down, 0.0, air)
        return self.params.air_time_weight * paid

    def episode_state(self) -> dict:
        """The feet's clocks (checkpoints carry them, so a resumed episode pays its landings exactly)."""
        return {
            "air_seconds": torch.from_numpy(self._air_seconds.copy()),
            "touching": torch.from_numpy(self._touching_before.copy()),
        }

    def load_episode_state(self, state: dict) -> None:
        self._air_seconds = state["air_seconds"].numpy().astype(np.float64)
        self._touching_before = state["touching"].numpy().astype(bool)

    def reset_model(self):
        qpos = self._noisy_start()
        drop_onto_floor(self.model, self.data, qpos, self._free_joint, self.built.floor_z, self.built.robot_geoms)
        qvel = self.params.reset_noise * self.np_random.standard_normal(self.model.nv)
        self.set_state(qpos, qvel)
        self.data.ctrl[:] = self._centre  # the last action of a new episode: none (0, the standing pose's targets)
        self._air_seconds = np.zeros(len(self._feet))  # every foot starts on the floor
        self._touching_before = np.ones(len(self._feet), dtype=bool)
        return self._get_obs()

    def _get_reset_info(self) -> dict:
        return {"x_position": float(self.data.qpos[self._base]), "y_position": float(self.data.qpos[self._base + 1])}

    def _get_obs(self) -> np.ndarray:
        built, data = self.built, self.data
        if built.default_pose is None:  # Ant-v5's layout: qpos without the base's x and y, then qvel
            qpos = np.delete(data.qpos, [self._base, self._base + 1])
            return np.concatenate([qpos, data.qvel]).astype(np.float64)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, data.qpos[self._base + 3 : self._base + 7])
        to_base = rot.reshape(3, 3).T  # world -> base frame
        dof = int(self.model.jnt_dofadr[self._free_joint])
        clock = [] if self._gait is None else self._gait.clock(data.time)
        return np.concatenate(
            [
                [data.qpos[self._base + 2] - built.floor_z],
                to_base @ np.array([0.0, 0.0, -1.0]),  # gravity as the base feels it
                to_base @ data.qvel[dof : dof + 3],  # a free joint's linear velocity is in the world frame,
                data.qvel[dof + 3 : dof + 6],  # its angular velocity in the body frame
                data.qpos[built.servo_qpos] - built.default_pose,
                data.qvel[built.servo_dof],
                (data.ctrl - self._centre) / self._half_range,
                clock,
            ]
        ).astype(np.float64)
