"""walk's trot generator: a periodic foot lift added to the PD servos' set points, which the policy corrects.

The policy-modulated trajectory generator of Iscen et al. 2018 (PMTG) and of ANYmal's rough-terrain
policies (Lee et al. 2020: a periodic foot-height generator, the policy's actions added to it), here in
joint space and for any leg bsn finds: for each foot, the joint-angle change that raises it straight up
is solved by inverse kinematics from the standing pose (damped least squares over the leg's own servos,
inside their ranges, at 40 points of the cycle: a 2- or 3-joint leg, bent or nearly straight), and the
generator sends each foot, at its phase psi = 2 pi t / period + phase, up by `lift x max(0, sin psi)`
(half the cycle in the air, half on the floor) and, with a stride, `-stride / 2 x cos psi` ahead (forward
in the air, back on the floor: the foot pushes the body on, and the generator walks by itself). Trot's phases: the diagonal pairs alternate (front-right
with rear-left, then front-left with rear-right); a biped's two feet alternate. The policy sees the clock
(sin and cos of 2 pi t / period) and adds its actions on top. With no stride (the default) zero action
steps in place and the direction is the policy's to learn; with one, compare against zero action, which
walks too.
"""

from __future__ import annotations

import mujoco
import numpy as np

from bsn.errors import RobotModelError
from bsn.tasks.model import TaskModel

CYCLE_STEPS = 40  # points of the cycle each foot's place is solved at; linear in between


class TrotGenerator:
    """Set-point offsets (radians per servo) of a trot at time t; built once per env from the standing pose."""

    def __init__(self, built: TaskModel, period: float, lift_fraction: float, stride_fraction: float = 0.0):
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
        self.stride = float(stride_fraction) * built.standing_height  # metres, front to back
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
        forward = _levelled(np.array([1.0, 0.0, 0.0]), up)
        # angles[f, j]: the servos' offsets that put foot f where the cycle wants it at phase 2 pi j / CYCLE_STEPS
        self.angles = np.zeros((len(feet), CYCLE_STEPS, model.nu))
        cycle = 2.0 * np.pi * np.arange(CYCLE_STEPS) / CYCLE_STEPS
        for f, sole in enumerate(soles):
            leg = [i for i in legs[f] if i not in shared]
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[sole]))
            if not leg:
                raise RobotModelError(
                    f"{built.source}: task.gait: every servo that moves foot {name!r} moves another foot too"
                )
            q = standing
            for j, psi in enumerate(cycle):  # around the cycle, each point from the last one's solution
                ahead, height = self.place(psi)
                goal = places[f] + ahead * forward + height * up
                q, miss = _reach(built, data, sole, leg, q, goal, base_rot, base_pos)
                if miss > max(0.1 * np.hypot(ahead, height), 1e-3):
                    raise RobotModelError(
                        f"{built.source}: task.gait: foot {name!r} cannot reach {height:.3f} m above and {ahead:+.3f} m "
                        f"ahead of its standing place within its joints' ranges (it misses by {miss:.3f} m); lower "
                        "task.gait_lift or task.gait_stride"
                    )
                self.angles[f, j] = q - standing  # only the leg's own servos moved

    def place(self, psi: np.ndarray | float) -> tuple:
        """Where a foot is sent at its phase psi, relative to where it stands: (metres ahead, metres up).
        Swing for psi in (0, pi): up by lift x sin(psi), from half a stride behind to half a stride ahead;
        stance for psi in (pi, 2 pi): on the floor, back again (pushing the body forward)."""
        return -0.5 * self.stride * np.cos(psi), self.lift * np.maximum(0.0, np.sin(psi))

    def clock(self, t: float) -> np.ndarray:
        """What the policy sees of the cycle: sin and cos of 2 pi t / period."""
        angle = 2.0 * np.pi * t / self.period
        return np.array([np.sin(angle), np.cos(angle)])

    def phase(self, t: float) -> np.ndarray:
        """Each foot's phase in [0, 2 pi) at time t."""
        return np.mod(2.0 * np.pi * t / self.period + self.phases, 2.0 * np.pi)

    def heights(self, t: float) -> np.ndarray:
        """Each foot's commanded lift in metres at time t (0 in stance)."""
        return self.place(self.phase(t))[1]

    def offsets(self, t: float) -> np.ndarray:
        """The servos' set-point offsets in radians at time t: each foot's solved angles at its phase."""
        point = self.phase(t) / (2.0 * np.pi) * CYCLE_STEPS
        before = np.minimum(point.astype(int), CYCLE_STEPS - 1)
        after = (before + 1) % CYCLE_STEPS  # the cycle closes
        weight = (point - before)[:, None]
        feet = np.arange(len(point))
        return np.sum((1 - weight) * self.angles[feet, before] + weight * self.angles[feet, after], axis=0)


def _levelled(axis: np.ndarray, up: np.ndarray) -> np.ndarray:
    """A base axis with its vertical part removed, unit length."""
    flat = axis - up * (up @ axis)
    return flat / np.linalg.norm(flat)


def _trot_phases(built: TaskModel, places: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Each foot's phase from where it stands around the feet's centre (base frame): four feet must be two
    in front and two behind, two left and two right, and the diagonal pairs (front-right with rear-left)
    alternate; two feet must be one left, one right, and alternate."""
    x = places @ _levelled(np.array([1.0, 0.0, 0.0]), up)
    y = places @ _levelled(np.array([0.0, 1.0, 0.0]), up)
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
