"""walk's trot generator: a periodic foot lift added to the PD servos' set points, which the policy corrects.

The policy-modulated trajectory generator of Iscen et al. 2018 (PMTG) and of ANYmal's rough-terrain
policies (Lee et al. 2020: a periodic foot-height generator, the policy's actions added to it), here in
joint space and for any leg bsn finds: for each foot, the joint-angle change that raises it straight up
is solved from the leg's Jacobian at the standing pose (least squares over the leg's servos, so a 2- or
3-joint leg both work), and the generator lifts each foot by `lift x max(0, sin(2 pi t / period + phase))`
(half the cycle in the air, half on the floor). Trot's phases: the diagonal pairs alternate (front-right
with rear-left, then front-left with rear-right); a biped's two feet alternate. The policy sees the clock
(sin and cos of 2 pi t / period) and adds its actions on top: with zero action the robot marches in
place; moving forward is what it learns.
"""

from __future__ import annotations

import mujoco
import numpy as np

from bsn.errors import RobotModelError
from bsn.tasks.model import TaskModel


class TrotGenerator:
    """Set-point offsets (radians per servo) of a trot at time t; built once per env from the standing pose."""

    def __init__(self, built: TaskModel, period: float, lift_fraction: float):
        if built.default_pose is None:
            raise RobotModelError(
                f"{built.source}: task.gait: trot moves the PD servos' set points, and this robot has none "
                "(its own actuators, or task.actuation: torque)"
            )
        feet = built.feet
        if len(feet) not in (2, 4):
            raise RobotModelError(
                f"{built.source}: task.gait: trot needs 2 or 4 feet and found {len(feet)} (name them with task.feet)"
            )
        self.period = float(period)
        self.lift = float(lift_fraction) * built.standing_height  # metres
        model = built.model
        data = mujoco.MjData(model)
        data.qpos[:] = built.start_qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        base_rot = data.xmat[built.base].reshape(3, 3)
        servo_dofs = [int(d) for d in built.servo_dof]
        self.directions = np.zeros((len(feet), model.nu))  # radians per metre of lift, per foot
        self.phases = np.zeros(len(feet))
        for f, geoms in enumerate(feet):
            sole = int(geoms[np.argmin(data.geom_xpos[geoms, 2])])  # the foot's lowest geom: what lifts off
            body = int(model.geom_bodyid[sole])
            jacp = np.zeros((3, model.nv))
            mujoco.mj_jac(model, data, jacp, None, data.geom_xpos[sole], body)
            leg = [i for i, d in enumerate(servo_dofs) if np.any(jacp[:, d] != 0)]
            if not leg:
                name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)
                raise RobotModelError(f"{built.source}: task.gait: no servo moves foot {name!r}")
            # The joint change that moves the sole (0, 0, 1) m in the base's frame, least squares over the leg.
            in_base = base_rot.T @ jacp[:, [servo_dofs[i] for i in leg]]
            change, *_ = np.linalg.lstsq(in_base, np.array([0.0, 0.0, 1.0]), rcond=None)
            self.directions[f, leg] = change
            x, y, _ = base_rot.T @ (data.geom_xpos[sole] - data.xpos[built.base])
            # Trot: the pair front-left + rear-right (x y > 0) is half a cycle after the other diagonal;
            # two feet: the left one is.
            self.phases[f] = np.pi if (x * y > 0 if len(feet) == 4 else y > 0) else 0.0

    def clock(self, t: float) -> np.ndarray:
        """What the policy sees of the cycle: sin and cos of 2 pi t / period."""
        angle = 2.0 * np.pi * t / self.period
        return np.array([np.sin(angle), np.cos(angle)])

    def heights(self, t: float) -> np.ndarray:
        """Each foot's commanded lift in metres at time t (0 in stance)."""
        return self.lift * np.maximum(0.0, np.sin(2.0 * np.pi * t / self.period + self.phases))

    def offsets(self, t: float) -> np.ndarray:
        """The servos' set-point offsets in radians at time t."""
        return self.heights(t) @ self.directions
