"""walk's trot generator: a periodic foot lift added to the PD servos' set points, which the policy corrects.

The policy-modulated trajectory generator of Iscen et al. 2018 (PMTG) and of ANYmal's rough-terrain
policies (Lee et al. 2020: a periodic foot-height generator, the policy's actions added to it), here in
joint space and for any leg bsn finds: for each foot, the joint-angle change that raises it straight up
is solved by inverse kinematics from the standing pose (damped least squares over the leg's servos, inside
their ranges, at ten heights up to the top of the swing: a 2- or 3-joint leg, bent or nearly straight),
and the generator lifts each foot by `lift x max(0, sin(2 pi t / period + phase))` (half the cycle in
the air, half on the floor). Trot's phases: the diagonal pairs alternate (front-right
with rear-left, then front-left with rear-right); a biped's two feet alternate. The policy sees the clock
(sin and cos of 2 pi t / period) and adds its actions on top: with zero action the robot marches in
place; moving forward is what it learns.
"""

from __future__ import annotations

import mujoco
import numpy as np

from bsn.errors import RobotModelError
from bsn.tasks.model import TaskModel

LIFT_STEPS = 10  # heights the lift is solved at, from the floor to the top of the swing; linear in between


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
        base_rot = data.xmat[built.base].reshape(3, 3).copy()
        base_pos = data.xpos[built.base].copy()
        up = base_rot.T @ np.array([0.0, 0.0, 1.0])  # straight up, in the (possibly tilted) base's frame
        soles = [int(geoms[np.argmin(data.geom_xpos[geoms, 2])]) for geoms in feet]  # what lifts off
        places = np.array([base_rot.T @ (data.geom_xpos[s] - base_pos) for s in soles])
        legs = [_leg_servos(built, data, s) for s in soles]
        # A servo that moves more than one foot (a spine, a waist) is no foot's to lift with.
        shared = {i for leg in legs for i in leg if sum(i in other for other in legs) > 1}
        self.phases = _trot_phases(built, places - places.mean(axis=0), up)
        standing = built.start_qpos[built.servo_qpos].copy()
        # angles[f, k]: the servos' offsets that hold foot f k / LIFT_STEPS of the lift above its standing place
        self.angles = np.zeros((len(feet), LIFT_STEPS + 1, model.nu))
        for f, sole in enumerate(soles):
            leg = [i for i in legs[f] if i not in shared]
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[sole]))
            if not leg:
                raise RobotModelError(
                    f"{built.source}: task.gait: every servo that moves foot {name!r} moves another foot too"
                )
            q = standing
            for k in range(1, LIFT_STEPS + 1):  # each height from the last one's solution
                height = self.lift * k / LIFT_STEPS
                q, miss = _reach(built, data, sole, leg, q, places[f] + height * up, base_rot, base_pos)
                if miss > max(0.1 * height, 1e-3):
                    raise RobotModelError(
                        f"{built.source}: task.gait: foot {name!r} cannot be lifted {height:.3f} m above its "
                        f"standing place within its joints' ranges (it misses by {miss:.3f} m); lower task.gait_lift"
                    )
                self.angles[f, k] = q - standing  # only the leg's own servos moved

    def clock(self, t: float) -> np.ndarray:
        """What the policy sees of the cycle: sin and cos of 2 pi t / period."""
        angle = 2.0 * np.pi * t / self.period
        return np.array([np.sin(angle), np.cos(angle)])

    def heights(self, t: float) -> np.ndarray:
        """Each foot's commanded lift in metres at time t (0 in stance)."""
        return self.lift * np.maximum(0.0, np.sin(2.0 * np.pi * t / self.period + self.phases))

    def offsets(self, t: float) -> np.ndarray:
        """The servos' set-point offsets in radians at time t: each foot's solved angles at its height."""
        if self.lift == 0:
            return np.zeros(self.angles.shape[2])
        step = np.clip(self.heights(t) / self.lift * LIFT_STEPS, 0.0, LIFT_STEPS)
        below = np.minimum(step.astype(int), LIFT_STEPS - 1)
        above = (step - below)[:, None]
        feet = np.arange(len(step))
        return np.sum((1 - above) * self.angles[feet, below] + above * self.angles[feet, below + 1], axis=0)


def _trot_phases(built: TaskModel, places: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Each foot's phase from where it stands around the feet's centre (base frame): four feet must be two
    in front and two behind, two left and two right, and the diagonal pairs (front-right with rear-left)
    alternate; two feet must be one left, one right, and alternate."""
    forward = np.array([1.0, 0.0, 0.0]) - up * up[0]  # the base's x and y axes, levelled
    left = np.array([0.0, 1.0, 0.0]) - up * up[1]
    x, y = places @ forward, places @ left
    if len(places) == 2:
        if abs(y[0] - y[1]) <= abs(x[0] - x[1]):  # side by side, not one behind the other
            raise RobotModelError(f"{built.source}: task.gait: trot needs one foot left and one right of the centre")
        return np.where(y > 0, np.pi, 0.0)
    if (x > 0).sum() != 2 or (y > 0).sum() != 2 or np.sign(x * y).sum() != 0:
        raise RobotModelError(
            f"{built.source}: task.gait: trot needs two feet in front and two behind, two left and two right, "
            "one of each pair on each diagonal (name the feet with task.feet)"
        )
    return np.where(x * y > 0, np.pi, 0.0)  # front-left and rear-right: half a cycle after the other diagonal


def _leg_servos(built: TaskModel, data: mujoco.MjData, sole: int) -> list[int]:
    """The servos (actuator indices) whose joints move the geom `sole`: its leg."""
    model = built.model
    jacp = np.zeros((3, model.nv))
    mujoco.mj_comPos(model, data)
    mujoco.mj_jac(model, data, jacp, None, data.geom_xpos[sole], int(model.geom_bodyid[sole]))
    leg = [i for i, d in enumerate(built.servo_dof) if np.any(jacp[:, int(d)] != 0)]
    if not leg:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[sole]))
        raise RobotModelError(f"{built.source}: task.gait: no servo moves foot {name!r}")
    return leg


def _reach(built, data, sole, leg, q, goal, base_rot, base_pos, iterations: int = 100) -> tuple[np.ndarray, float]:
    """Damped least squares from servo angles q (the base held at its start pose) until the sole's centre is at
    `goal` in the base's frame, inside the joints' ranges: the angles and how far the sole still is from it."""
    model = built.model
    joints = model.actuator_trnid[leg, 0]
    limited = model.jnt_limited[joints].astype(bool)
    low = np.where(limited, model.jnt_range[joints, 0], -np.inf)
    high = np.where(limited, model.jnt_range[joints, 1], np.inf)
    dofs = [int(built.servo_dof[i]) for i in leg]
    q = q.copy()
    jacp = np.zeros((3, model.nv))
    miss = np.inf
    for attempt in range(iterations + 1):
        data.qpos[:] = built.start_qpos
        data.qpos[built.servo_qpos] = q
        mujoco.mj_kinematics(model, data)
        error = goal - base_rot.T @ (data.geom_xpos[sole] - base_pos)
        miss = float(np.linalg.norm(error))
        if miss < 1e-5 or attempt == iterations:  # the miss is of the angles returned
            break
        mujoco.mj_comPos(model, data)
        mujoco.mj_jac(model, data, jacp, None, data.geom_xpos[sole], int(model.geom_bodyid[sole]))
        jac = base_rot.T @ jacp[:, dofs]
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(3), error)
        q[leg] = np.clip(q[leg] + step, low, high)
    return q, miss
