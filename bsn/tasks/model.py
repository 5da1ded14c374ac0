"""The MuJoCo model of a task, built with MjSpec from a robot's MJCF or URDF.

What bsn adds to or changes in the robot's own model, in this order:

- URDF: MuJoCo's own URDF import, with static links kept as bodies (`fusestatic` off, so the
  bodies are the URDF's links), `balanceinertia` on and massless links given 1 g and 1e-6 kg m^2
  (ROS and pybullet accept both). Mesh files are found relative to the file (and a
  `<mujoco><compiler meshdir>`), through `package://NAME/...` (ROS_PACKAGE_PATH,
  AMENT_PREFIX_PATH, or a folder NAME at or above the file) or `file://`; meshes MuJoCo cannot
  decode (ASCII STL, DAE, PLY) are read with trimesh, and missing or unreadable ones become
  small spheres, with a warning. Links do not collide with each other unless `self_collision`.
- MJCF: compiled as written; when asset files are missing, mesh geoms become small spheres.
- keyframe 0, where the model has one, gives the start pose (its joint values, by joint name).
- walk: a free joint on the base unless it has one. reach: the base's free joint removed, a site
  on the end effector, a mocap target marker, and gravity compensation when asked.
- an actuator per actuated joint where the model has no actuators, in the order `bsn.robots` reads
  them (URDF: actuated joints in file order; MJCF: hinge and slide joints in model order). For
  walk's default `actuation: position`, a PD servo (MuJoCo's position actuator, kp = `stiffness`,
  kv = `damping`, the torque clipped to the joint's effort limit where the file gives one, the
  implicitfast integrator so the damping is stable at any stiffness) whose control range is the
  standing pose +- `action_scale`; the standing pose is the default pose settled on the floor
  under that hold (`_stand`). Otherwise (reach, `actuation: torque`) a motor: control range
  [-1, 1] and gear = the joint's effort limit (or `default_effort`).
- a floor (unless the model has a plane in its worldbody), a light (unless it has one) and a
  camera that follows the robot.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from bsn.errors import RobotModelError
from bsn.robots.model import RobotModel
from bsn.spec.tasks import ReachTask, WalkTask

_GEOM = mujoco.mjtGeom
_JNT = mujoco.mjtJoint
TARGET_BODY = "bsn_target"  # the reach target's mocap body; not part of the robot
EFFECTOR_SITE = "bsn_end_effector"
CAMERA = "bsn_camera"
MIN_STANDING_HEIGHT = 0.02  # metres: below this the base origin is at the feet, not the trunk
_DECODED = {".stl", ".obj", ".msh"}  # what MuJoCo reads itself
MOVING_JOINTS = (int(_JNT.mjJNT_HINGE), int(_JNT.mjJNT_SLIDE))  # ints: model arrays hold numpy ints


@dataclass
class TaskModel:
    """A compiled model and what the task's environment needs to know about it."""

    model: mujoco.MjModel
    source: str  # the model file, for messages
    task: str | None  # "walk", "reach", or None (a still for `bsn draw --render`)
    start_qpos: np.ndarray  # the start pose, for walk dropped onto the floor
    floor_z: float
    base: int  # body id: walk's floating base, reach's fixed root
    robot_geoms: np.ndarray  # collision geoms of the robot (the ones that touch the floor)
    standing_height: float = 0.0  # walk: the base's height above the floor in the start pose
    end_effector: int = -1  # reach: the end effector's site id
    target: int = -1  # reach: the target's mocap index
    chain: list[int] = field(default_factory=list)  # reach: joint ids from the base to the end effector
    # walk with `actuation: position`: the servos' joints (qpos and dof addresses, actuator order) and the
    # standing pose their targets centre on; None for motors and a model's own actuators
    servo_qpos: np.ndarray | None = None
    servo_dof: np.ndarray | None = None
    default_pose: np.ndarray | None = None
    standing_source: str = ""  # where the standing pose came from, for `bsn suggest`'s comments
    feet: list[np.ndarray] = field(default_factory=list)  # walk: each foot's collision geoms (feet air time)
    gait: Any = None  # walk with task.gait: its generator (bsn.tasks.gait.TrotGenerator)


def model_kind(path: Path) -> str:
    """'urdf' or 'mjcf', from the suffix, else from the root element."""
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        return "urdf"
    if suffix in (".xml", ".mjcf"):
        return "mjcf"
    head = path.read_text(errors="replace")[:4000]
    return "urdf" if "<robot" in head else "mjcf"


def _one_line(exc: Exception) -> str:
    """MuJoCo's multi-line error ('Error: ...\\nElement name ..., id 3') as one line."""
    lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
    return "; ".join(line.removeprefix("Error: ") for line in lines)


# -- reading the robot ------------------------------------------------------------------------


def _mesh_path(filename: str, folder: Path, meshdir: str) -> Path | None:
    """Where a URDF mesh file is, as ROS and pybullet look for it; None when it is nowhere."""
    candidates: list[Path] = []
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        roots = [Path(p) / package for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
        roots += [Path(p) / "share" / package for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
        for up in (folder, *folder.parents):
            roots += [up] if up.name == package else []
            roots.append(up / package)
        candidates += [root / rest for root in roots] + [folder / rest]
        relative = Path(rest)
    elif filename.startswith("file://"):
        relative = Path(filename[len("file://") :])
        candidates.append(relative)
    else:
        relative = Path(filename)
        candidates += [relative] if relative.is_absolute() else [folder / meshdir / relative, folder / relative]
    # MuJoCo's strippath: the bare file name in the mesh folder.
    candidates += [folder / meshdir / relative.name, folder / relative.name]
    return next((c.resolve() for c in candidates if c.is_file()), None)


def _binary_stl(path: Path) -> bool:
    data = path.read_bytes()
    return len(data) >= 84 and len(data) == 84 + 50 * int.from_bytes(data[80:84], "little")


def _read_with_trimesh(mesh, path: Path) -> bool:
    """Give a mesh its vertices and faces from trimesh; False when trimesh cannot read the file."""
    try:
        import trimesh

        loaded = trimesh.load(str(path), force="mesh", process=False)
        vertices, faces = np.asarray(loaded.vertices, dtype=float), np.asarray(loaded.faces, dtype=int)
    except Exception:  # any reader error means: not readable here
        return False
    if len(vertices) < 4 or len(faces) == 0:
        return False
    mesh.file = ""
    mesh.uservert = vertices.ravel().tolist()
    mesh.userface = faces.ravel().tolist()
    return True


def _fix_urdf_meshes(spec: mujoco.MjSpec, path: Path) -> None:
    folder = path.parent
    lost = []
    for mesh in list(spec.meshes):
        found = _mesh_path(mesh.file, folder, spec.meshdir or "")
        if (
            found is not None
            and found.suffix.lower() in _DECODED
            and (found.suffix.lower() != ".stl" or _binary_stl(found))
        ):
            mesh.file = str(found)
        elif found is None or not _read_with_trimesh(mesh, found):
            lost.append((mesh, mesh.file))
    for mesh, _ in lost:
        for geom in spec.geoms:
            if geom.type == _GEOM.mjGEOM_MESH and geom.meshname == mesh.name:
                geom.type, geom.meshname, geom.size = _GEOM.mjGEOM_SPHERE, "", [0.01, 0, 0]
        spec.delete(mesh)
    if lost:
        names = ", ".join(sorted({f for _, f in lost}))
        warnings.warn(f"{path}: meshes not found or not readable, replaced by 1 cm spheres: {names}", stacklevel=4)
    spec.strippath = False  # the paths are resolved now


def _read_urdf(path: Path):
    """MjSpec of a URDF, and its XML root (for the actuated joints and the root link)."""
    from bsn.robots.urdf_model import read_urdf_xml

    root = read_urdf_xml(path)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:
        raise RobotModelError(f"{path}: MuJoCo cannot import this URDF: {_one_line(exc)}") from None
    spec.compiler.fusestatic = False
    # The import already left out visual geoms unless the URDF asks for them; discardvisual at
    # compile time would also drop the floor's material.
    spec.compiler.discardvisual = False
    spec.compiler.balanceinertia = True
    spec.compiler.boundmass, spec.compiler.boundinertia = 1e-3, 1e-6
    _fix_urdf_meshes(spec, path)
    return spec, root


def _read_mjcf(path: Path) -> mujoco.MjSpec:
    from bsn.robots.mujoco_model import _strip_file_assets

    try:
        spec = mujoco.MjSpec.from_file(str(path))
        spec.copy().compile()  # a copy: a failed compile can leave the spec half-changed
    except Exception as exc:
        message = _one_line(exc)
        if "Error opening file" not in message:
            raise RobotModelError(f"{path}: cannot load MJCF: {message}") from None
        spec = mujoco.MjSpec.from_file(str(path))
        _strip_file_assets(spec)
        warnings.warn(f"{path}: asset files are missing; mesh geoms replaced by spheres", stacklevel=4)
    return spec


# -- the task's changes ------------------------------------------------------------------------


def _subtree(body) -> list:
    out = [body]
    for child in body.bodies:
        out += _subtree(child)
    return out


def _joint_count(body) -> int:
    return sum(len(b.joints) for b in _subtree(body))


def _walk_base(spec: mujoco.MjSpec, task: WalkTask, path: Path, urdf_root) -> str:
    """Name of the floating base, given a free joint when it has none."""
    if urdf_root is not None and any(link.get("name") == "world" for link in urdf_root.findall("link")):
        raise RobotModelError(
            f"{path}: no floating base for walk: the URDF's root link is 'world', which fixes the robot "
            "to the ground; remove the 'world' link and its joint so the robot can move"
        )
    tops = list(spec.worldbody.bodies)
    if task.base is not None:
        base = spec.body(task.base)
        if base is None or base.name not in [b.name for b in tops]:
            names = ", ".join(b.name for b in tops) or "none"
            raise RobotModelError(f"{path}: walk: base {task.base!r} is not a top-level body (those are: {names})")
    else:
        free = [b for b in tops if any(j.type == _JNT.mjJNT_FREE for j in b.joints)]
        if not tops:
            raise RobotModelError(f"{path}: no floating base for walk: the model has no bodies")
        # The robot is the top body with the most joints below it (a free prop in the scene has one);
        # max keeps the first of equals.
        base = max(free or tops, key=_joint_count)
    joints = list(base.joints)
    if not joints:
        base.add_freejoint(name="bsn_free")
    elif len(joints) > 1 or joints[0].type != _JNT.mjJNT_FREE:
        kinds = ", ".join(f"{j.name or '?'} ({str(j.type).split('_')[-1].lower()})" for j in joints)
        raise RobotModelError(
            f"{path}: no floating base for walk: body {base.name!r} is attached to the world by joints "
            f"{kinds}; walk needs a base with a free joint or no joint"
        )
    return base.name


def _depths(spec: mujoco.MjSpec) -> dict[str, int]:
    depth = {spec.worldbody.name: 0}
    for body in spec.bodies[1:]:  # parents come first
        depth[body.name] = depth[body.parent.name] + 1
    return depth


def _reach_chain(spec: mujoco.MjSpec, task: ReachTask, path: Path) -> tuple[str, str]:
    """(root body, end effector body) after removing any free joint of the arm."""
    for top in spec.worldbody.bodies:
        for joint in [j for j in top.joints if j.type == _JNT.mjJNT_FREE]:
            spec.delete(joint)
    bodies = [b for b in spec.bodies[1:] if b.name != TARGET_BODY]
    if task.end_effector is not None:
        effector = spec.body(task.end_effector)
        if effector is None or effector.name not in [b.name for b in bodies]:
            listed = ", ".join(b.name for b in bodies[:40])
            raise RobotModelError(f"{path}: reach: unknown end_effector body {task.end_effector!r}; bodies: {listed}")
    else:
        depth = _depths(spec)
        effector = max(bodies, key=lambda b: depth[b.name]) if bodies else None
    moving = []
    body = effector
    while body is not None and body.name != spec.worldbody.name:
        moving += [j for j in body.joints if j.type in (_JNT.mjJNT_HINGE, _JNT.mjJNT_SLIDE)]
        top, body = body, body.parent
    if effector is None or not moving:
        where = f"end effector {effector.name!r}" if effector is not None else "any body"
        raise RobotModelError(f"{path}: no chain for reach: no hinge or slide joint moves {where}")
    return top.name, effector.name


def _add_motors(spec: mujoco.MjSpec, names: list[str], default_effort: float) -> None:
    for name in names:
        joint = spec.joint(name)
        if joint is None or joint.type not in (_JNT.mjJNT_HINGE, _JNT.mjJNT_SLIDE):
            continue  # a URDF floating or planar joint: not one motor's job
        effort = float(np.max(np.abs(joint.actfrcrange)))
        motor = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.set_to_motor()
        motor.gear[0] = effort if effort > 0 else default_effort
        motor.ctrllimited, motor.ctrlrange = mujoco.mjtLimited.mjLIMITED_TRUE, [-1.0, 1.0]


def _add_servos(spec: mujoco.MjSpec, names: list[str]) -> None:
    """PD position servos (walk, `actuation: position`); gains and control ranges are set after compiling,
    from the robot's mass and standing pose (`_stand`)."""
    for name in names:
        joint = spec.joint(name)
        if joint is None or joint.type not in (_JNT.mjJNT_HINGE, _JNT.mjJNT_SLIDE):
            continue
        effort = float(np.max(np.abs(joint.actfrcrange)))
        servo = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        servo.set_to_position(kp=1.0, kv=0.0)
        servo.ctrllimited, servo.ctrlrange = mujoco.mjtLimited.mjLIMITED_TRUE, [-1.0, 1.0]
        if effort > 0:
            servo.forcelimited, servo.forcerange = mujoco.mjtLimited.mjLIMITED_TRUE, [-effort, effort]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def _bound_controls(spec: mujoco.MjSpec, path: Path) -> None:
    """Give actuators without a control range [-1, 1]: an action space must be bounded."""
    unbounded = [
        a
        for a in spec.actuators
        if a.ctrllimited == mujoco.mjtLimited.mjLIMITED_FALSE
        or (a.ctrllimited == mujoco.mjtLimited.mjLIMITED_AUTO and a.ctrlrange[0] >= a.ctrlrange[1])
    ]
    for actuator in unbounded:
        actuator.ctrllimited, actuator.ctrlrange = mujoco.mjtLimited.mjLIMITED_TRUE, [-1.0, 1.0]
    if unbounded:
        names = ", ".join(a.name or f"#{a.id}" for a in unbounded)
        warnings.warn(f"{path}: actuators without a control range get [-1, 1]: {names}", stacklevel=4)


def _add_scene(spec: mujoco.MjSpec) -> bool:
    """A checkered floor unless the world has a plane, a light unless it has one. True if a floor was added."""
    if not any(body.lights for body in spec.bodies):
        spec.worldbody.add_light(
            name="bsn_light",
            pos=[0, 0, 6],
            dir=[0, 0, -1],
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
            diffuse=[0.8, 0.8, 0.8],
            castshadow=True,
        )
    if any(g.type == _GEOM.mjGEOM_PLANE for g in spec.worldbody.geoms):
        return False
    if not any(t.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX for t in spec.textures):
        spec.add_texture(
            name="bsn_sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=[0.4, 0.6, 0.8],
            rgb2=[0.0, 0.0, 0.0],
            width=512,
            height=3072,
        )
    spec.add_texture(
        name="bsn_grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.2, 0.3, 0.4],
        rgb2=[0.1, 0.15, 0.2],
        width=300,
        height=300,
    )
    material = spec.add_material(name="bsn_grid", texrepeat=[4, 4], texuniform=True, reflectance=0.1)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "bsn_grid"
    spec.worldbody.add_geom(
        name="bsn_floor",
        type=_GEOM.mjGEOM_PLANE,
        size=[0, 0, 0.05],
        material="bsn_grid",
        contype=1,
        conaffinity=1,
        condim=3,
    )
    return True


def _start_values(spec: mujoco.MjSpec, path: Path) -> dict[str, np.ndarray]:
    """Joint name -> qpos values of keyframe 0; the keys are then deleted (bsn may add or remove joints)."""
    values: dict[str, np.ndarray] = {}
    keys = list(spec.keys)
    if keys and len(keys[0].qpos):
        qpos, at = np.asarray(keys[0].qpos, dtype=float), 0
        sizes = {_JNT.mjJNT_FREE: 7, _JNT.mjJNT_BALL: 4}
        for joint in spec.joints:
            size = sizes.get(joint.type, 1)
            if at + size <= len(qpos):
                values[joint.name] = qpos[at : at + size]
            at += size
        if at != len(qpos):
            warnings.warn(
                f"{path}: keyframe 0 does not fit the model's joints; starting from the zero pose", stacklevel=4
            )
            values = {}
    for key in keys:
        spec.delete(key)
    return values


# -- after compiling ---------------------------------------------------------------------------


def lowest_point(model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray) -> float:
    """Lowest world z of the given geoms (exact for spheres, capsules, cylinders and boxes; the
    bounding box for other shapes). Needs mj_kinematics."""
    low = np.inf
    for g in geoms:
        centre, rot, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        kind = int(model.geom_type[g])
        if kind == _GEOM.mjGEOM_SPHERE:
            z = centre[2] - size[0]
        elif kind == _GEOM.mjGEOM_CAPSULE:
            z = centre[2] - abs(rot[2, 2]) * size[1] - size[0]
        elif kind == _GEOM.mjGEOM_CYLINDER:
            z = centre[2] - abs(rot[2, 2]) * size[1] - size[0] * np.sqrt(max(0.0, 1 - rot[2, 2] ** 2))
        else:  # box, ellipsoid, mesh: the local bounding box
            box_centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
            z = centre[2] + rot[2] @ box_centre - np.abs(rot[2]) @ half
        low = min(low, float(z))
    return low


def drop_onto_floor(model, data, qpos: np.ndarray, base_joint: int, floor_z: float, geoms: np.ndarray) -> None:
    """Shift a free base in qpos (in place) so its lowest collision geom rests on the floor."""
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    qpos[model.jnt_qposadr[base_joint] + 2] += floor_z - lowest_point(model, data, geoms)


# MuJoCo's warnings for a simulation that diverged (it then resets the data to qpos0)
DIVERGED_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
)


def divergences(data: mujoco.MjData) -> int:
    """How often MuJoCo's simulation of `data` has diverged so far (it then resets the data to qpos0 and goes on)."""
    return sum(data.warning[w].number for w in DIVERGED_WARNINGS)


SETTLE_SECONDS = 1.0  # simulated time the standing pose is held to find where the robot comes to rest
CHECK_SECONDS = 3.0  # then held again from that rest: it stands if it is still up after this
MIN_SETTLED_HEIGHT = 0.7  # the base may sink to this fraction of its height as dropped, no lower
MIN_SETTLED_UPRIGHT = 0.9  # cosine of the base's tilt after settling (about 25 degrees)
# Default kp = this x the robot's weight x its standing height, per radian: the torque a joint needs to
# hold up a share of the body scales with both. 1 gives Playground's Go1 kp (35) but let Go1 (12.7 kg)
# sink and tip within a 1,000-step episode from its own home pose; 2 held it, Spot (50 kg) and the
# fixture quadruped (7.4 kg) for whole episodes at zero action.
STIFFNESS_PER_WEIGHT_HEIGHT = 2.0
SERVO_DAMPING_S = 0.02  # default kv / kp in seconds (Go1 in MuJoCo Playground: 0.5 / 35 ~ 0.014; legged_gym 0.025)


STANDING_CANDIDATES = (0.0, 0.25, 0.5)  # fractions of the way from the clipped zero pose to the ranges' middles


def _stand(built: TaskModel, task: WalkTask, path: Path, keyframe: bool, accept=None) -> None:
    """Set the PD servos' gains and control ranges and find the standing pose. Tried in turn: the given
    pose (task default_pose, else keyframe 0), or for a model with neither the zero pose clipped into
    the joints' ranges and then poses STANDING_CANDIDATES of the way from it to the middle of each
    joint's range (legs folded towards a crouch); each dropped onto the floor and held by the servos
    at zero action for SETTLE_SECONDS, where it comes to rest is the candidate start pose, which is held
    again from rest for CHECK_SECONDS. The first that stays up through both (base height and
    uprightness) is the start pose; `accept(built)`, where given, may still refuse it with a reason (the
    gait's feet cannot reach their cycle from it) and the search goes on. Raises RobotModelError when none
    does."""
    model = built.model
    joints = model.actuator_trnid[:, 0]
    qadr, dadr = model.jnt_qposadr[joints], model.jnt_dofadr[joints]
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(j)) for j in joints]
    limited = model.jnt_limited[joints].astype(bool)
    low = np.where(limited, model.jnt_range[joints, 0], -np.inf)
    high = np.where(limited, model.jnt_range[joints, 1], np.inf)
    zero = np.clip(built.start_qpos[qadr], low, high)
    given = dict(task.default_pose or {})
    for joint, angle in given.items():
        if joint not in names:
            raise RobotModelError(
                f"{path}: task.default_pose: {joint!r} is not a joint bsn drives (those are: {', '.join(names)})"
            )
        i = names.index(joint)
        if not low[i] <= angle <= high[i]:
            raise RobotModelError(
                f"{path}: task.default_pose: {joint} = {angle} is outside the joint's range [{low[i]}, {high[i]}]"
            )
        zero[i] = angle
    middle = np.where(limited, (model.jnt_range[joints, 0] + model.jnt_range[joints, 1]) / 2, zero)  # no inf - inf
    fractions = (0.0,) if given or keyframe else STANDING_CANDIDATES
    source = "task.default_pose" if given else "keyframe 0" if keyframe else "the zero pose clipped into range"
    tried, poses = [], []
    for fraction in fractions:
        pose = zero + fraction * (middle - zero)
        if any(np.allclose(pose, p) for p in poses):  # a joint already at its range's middle moves no further
            continue
        poses.append(pose)
        outcome = _settle(built, task, pose)
        if isinstance(outcome, np.ndarray):
            before = (built.start_qpos, built.standing_height)
            built.start_qpos = outcome
            built.standing_height = float(outcome[model.jnt_qposadr[_free_joint(built)] + 2] - built.floor_z)
            built.servo_qpos, built.servo_dof, built.default_pose = qadr, dadr, pose
            built.standing_source = (
                source
                if fraction == 0
                else f"{source}, moved {fraction:.0%} of the way to the middle of each joint's range"
            )
            refused = accept(built) if accept is not None else None
            if refused is None:
                return
            built.start_qpos, built.standing_height = before
            built.servo_qpos = built.servo_dof = built.default_pose = None
            built.standing_source = ""
            pose_text = "[" + ", ".join(f"{a:.2f}" for a in pose) + "]"
            outcome = f"pose {pose_text} stands, but {refused}"
        tried.append(outcome)
    raise RobotModelError(
        f"{path}: no standing pose for walk from {source}: held by PD servos at zero action for "
        f"{SETTLE_SECONDS:g} s, then {CHECK_SECONDS:g} s more from where it came to rest, "
        + "; ".join(tried)
        + ". Give task.default_pose {JOINT: angle} (a pose it stands in), a higher task.stiffness, or "
        "task.actuation: torque"
    )


def _gait_fits(task: WalkTask):
    """walk's gait as a standing pose's last check: sets built.gait and returns None, or the reason the gait
    cannot run from that pose (refuse=True: raises it, for a robot without servos)."""
    from bsn.tasks.gait import TrotGenerator  # it reads a built model; imported here, not at the top

    def check(built: TaskModel, refuse: bool = False) -> str | None:
        try:
            built.gait = TrotGenerator(built, task.gait_period, task.gait_lift, task.gait_stride)
        except RobotModelError as exc:
            if refuse:
                raise
            return str(exc).removeprefix(f"{built.source}: task.gait: ")
        return None

    return check


def _free_joint(built: TaskModel) -> int:
    return next(j for j in range(built.model.njnt) if built.model.jnt_bodyid[j] == built.base)


def _settle(built: TaskModel, task: WalkTask, pose: np.ndarray) -> np.ndarray | str:
    """Gains and control ranges for `pose`, then the robot dropped in it and held: the settled qpos
    (back over the start point, on the floor), or what went wrong."""
    model = built.model
    qadr = model.jnt_qposadr[model.actuator_trnid[:, 0]]
    free = _free_joint(built)
    base = int(model.jnt_qposadr[free])
    qpos = built.start_qpos.copy()
    qpos[qadr] = pose
    data = mujoco.MjData(model)
    drop_onto_floor(model, data, qpos, free, built.floor_z, built.robot_geoms)
    dropped = float(qpos[base + 2] - built.floor_z)
    mass = float(model.body_subtreemass[built.base])
    gravity = float(np.linalg.norm(model.opt.gravity))
    kp = task.stiffness if task.stiffness is not None else STIFFNESS_PER_WEIGHT_HEIGHT * mass * gravity * dropped
    kv = task.damping if task.damping is not None else SERVO_DAMPING_S * kp
    # torque = kp * (pose + action_scale * ctrl - q) - kv * qdot, with ctrl (the action) in [-1, 1]: a
    # position servo whose target offset is scaled inside the actuator, so the policy's actions (and the
    # entropy its temperature targets) are in [-1, 1] units whatever the action scale, as in legged_gym.
    model.actuator_gainprm[:, 0] = kp * task.action_scale
    model.actuator_biasprm[:, :3] = np.stack([kp * pose, np.full_like(pose, -kp), np.full_like(pose, -kv)], axis=1)
    model.actuator_ctrlrange[:] = [-1.0, 1.0]
    up_in_base = _rotation(qpos[base + 3 : base + 7]).T @ np.array([0.0, 0.0, 1.0])
    pose_text = "[" + ", ".join(f"{a:.2f}" for a in pose) + "]"
    gains = f"kp {kp:.3g}, kv {kv:.3g}"
    # Held once from the drop to find where it comes to rest (the start pose), then again from that rest
    # pose at zero velocity for longer, as every episode starts: a robot that only topples slowly (a
    # humanoid on straight legs) is still up after the first hold, not after the second.
    rest = None
    for seconds in (SETTLE_SECONDS, CHECK_SECONDS):
        mujoco.mj_resetData(model, data)  # no solver warm start or time carried over: an episode's reset
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos if rest is None else rest, 0.0, 0.0
        diverged_before = divergences(data)
        for _ in range(max(1, round(seconds / model.opt.timestep))):
            mujoco.mj_step(model, data)
        height = float(data.qpos[base + 2] - built.floor_z)
        upright = float((_rotation(data.qpos[base + 3 : base + 7]) @ up_in_base)[2])
        # MuJoCo resets a diverged simulation to qpos0 and goes on: its warnings, not qpos, tell.
        if divergences(data) != diverged_before or not np.isfinite(data.qpos).all():
            return f"pose {pose_text}: the simulation diverged ({gains})"
        if height < MIN_SETTLED_HEIGHT * dropped or upright < MIN_SETTLED_UPRIGHT:
            when = "" if rest is None else f" {seconds:g} s after a restart from where it had come to rest"
            return (
                f"pose {pose_text} ({gains}): the base sank from {dropped:.3f} m to {height:.3f} m "
                f"and tilted to cos {upright:.2f}{when}"
            )
        if rest is None:
            rest = data.qpos.copy()
            rest[base : base + 2] = qpos[base : base + 2]  # back over the start point
            drop_onto_floor(model, data, rest, free, built.floor_z, built.robot_geoms)
    return rest


def _rotation(quat: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


def _subtree_ids(model: mujoco.MjModel, root: int) -> set[int]:
    ids = {root}
    for b in range(root + 1, model.nbody):  # children follow their parents
        if int(model.body_parentid[b]) in ids:
            ids.add(b)
    return ids


def walk_feet(built: TaskModel, patterns: list[str] | None) -> list[np.ndarray]:
    """The collision geoms of each foot, in body order. Named (task.feet: body names or regular expressions,
    whole-name matches): each body below the base that a pattern matches, with its subtree's geoms. Else the
    bodies at the end of every chain below the base (no children) that have collision geoms: a quadruped's
    feet, but also a humanoid's hands. Raises RobotModelError for a pattern that matches no body below the
    base, or a foot with no collision geom."""
    model, base = built.model, built.base
    below = sorted(_subtree_ids(model, base) - {base})
    robot = set(int(g) for g in built.robot_geoms)

    def geoms_of(bodies: set[int]) -> np.ndarray:
        return np.array([g for g in sorted(robot) if int(model.geom_bodyid[g]) in bodies], dtype=int)

    if patterns is None:
        parents = set(int(p) for p in model.body_parentid[1:])
        feet = [geoms_of({b}) for b in below if b not in parents]
        return [g for g in feet if len(g)]
    names = {b: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in below}
    chosen: list[int] = []
    for pattern in patterns:
        try:
            matcher = re.compile(pattern)
        except re.error as exc:
            raise RobotModelError(
                f"{built.source}: task.feet: {pattern!r} is not a regular expression: {exc}"
            ) from None
        matched = [b for b in below if matcher.fullmatch(names[b]) or names[b] == pattern]
        if not matched:
            raise RobotModelError(
                f"{built.source}: task.feet: {pattern!r} matches no body below the base (those are: "
                f"{', '.join(names[b] for b in below)})"
            )
        chosen += [b for b in matched if b not in chosen]
    for body in chosen:  # a foot inside another foot would share its geoms: which one touched could not be told
        inside = [other for other in chosen if other != body and body in _subtree_ids(model, other)]
        if inside:
            raise RobotModelError(
                f"{built.source}: task.feet: body {names[body]!r} is part of foot {names[inside[0]]!r}; name one of them"
            )
    feet = []
    for body in sorted(chosen):
        geoms = geoms_of(_subtree_ids(model, body))
        if not len(geoms):
            raise RobotModelError(
                f"{built.source}: task.feet: body {names[body]!r} has no collision geom to touch the floor with"
            )
        feet.append(geoms)
    return feet


def _place_camera(model: mujoco.MjModel, data: mujoco.MjData, bodies: set[int], focus: int) -> None:
    """Put the camera beside the robot, looking at it, at a distance that fits it."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA)
    points = data.xpos[sorted(bodies)]
    size = max(float(np.ptp(points, axis=0).max()), 0.3)
    offset = np.array([0.0, -2.5 * size, 0.9 * size])
    z = offset / np.linalg.norm(offset)  # a camera looks along its -z axis, so z points at the camera
    x = np.array([1.0, 0.0, 0.0])
    y = np.cross(z, x)
    mat = np.stack([x, y, z], axis=1)  # columns: the camera's axes in world coordinates
    model.cam_pos0[cam] = offset
    model.cam_mat0[cam] = mat.ravel()
    model.cam_pos[cam] = offset + data.xpos[focus] - data.xpos[int(model.cam_bodyid[cam])]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.ravel())
    model.cam_quat[cam] = quat


# -- the whole build ---------------------------------------------------------------------------


def build(path: str | Path, task: WalkTask | ReachTask | None, kind: str | None = None) -> TaskModel:
    """Compile the task's model. Raises RobotModelError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise RobotModelError(f"{path}: model file not found")
    kind = kind or model_kind(path)
    urdf_root = None
    if kind == "urdf":
        spec, urdf_root = _read_urdf(path)
    else:
        spec = _read_mjcf(path)
    for i, joint in enumerate(spec.joints):
        if not joint.name:  # keyframe values, motors and spec selectors all go by joint name
            joint.name = f"bsn_joint{i}"
    for i, body in enumerate(spec.bodies):
        if not body.name:  # the base, the end effector and the camera are found by body name
            body.name = f"bsn_body{i}"
    start = _start_values(spec, path)
    name = task.name if task is not None else None
    base = effector = None
    if name == "walk":
        base = _walk_base(spec, task, path, urdf_root)
    elif name == "reach":
        base, effector = _reach_chain(spec, task, path)
        spec.body(effector).add_site(name=EFFECTOR_SITE, pos=list(task.end_effector_offset), size=[0.01, 0, 0])
        if task.gravity_compensation:
            for body in spec.bodies[1:]:
                body.gravcomp = 1.0
    servos = False
    if len(spec.actuators) == 0:
        from bsn.robots.urdf_model import actuated_joints

        names = actuated_joints(urdf_root) if urdf_root is not None else [j.name for j in spec.joints]
        servos = name == "walk" and task.actuation != "torque"
        if servos:
            _add_servos(spec, names)
        else:
            _add_motors(spec, names, task.default_effort if task is not None else 10.0)
    elif name == "walk" and task.actuation is not None:
        raise RobotModelError(
            f"{path}: the model has {len(spec.actuators)} actuators of its own, which walk keeps; "
            f"task.actuation ({task.actuation}) only applies to a model without actuators"
        )
    _bound_controls(spec, path)
    if urdf_root is not None and not (task is not None and task.self_collision):
        for geom in spec.geoms:  # robot geoms touch the floor (conaffinity 1) but not each other
            if geom.contype or geom.conaffinity:
                geom.contype, geom.conaffinity = 1, 0
    added_floor = _add_scene(spec)
    if name == "reach":
        target = spec.worldbody.add_body(name=TARGET_BODY, mocap=True)
        target.add_geom(
            type=_GEOM.mjGEOM_SPHERE, size=[0.025, 0, 0], rgba=[0.9, 0.2, 0.2, 0.8], contype=0, conaffinity=0
        )
    if task is not None and task.timestep is not None:
        spec.option.timestep = task.timestep
    top = spec.body(base) if base is not None else None
    camera_parent = top if name == "walk" else spec.worldbody
    camera = camera_parent.add_camera(name=CAMERA)
    camera.mode = mujoco.mjtCamLight.mjCAMLIGHT_TRACK if name == "walk" else mujoco.mjtCamLight.mjCAMLIGHT_FIXED
    try:
        model = spec.compile()
    except Exception as exc:
        what = "MuJoCo cannot import this URDF" if kind == "urdf" else "cannot load MJCF"
        raise RobotModelError(f"{path}: {what}: {_one_line(exc)}") from None
    built = _finish(model, path, name, start, base, effector, added_floor)
    if name == "walk":
        built.feet = walk_feet(built, task.feet)
    if servos:
        _stand(built, task, path, keyframe=bool(start), accept=_gait_fits(task) if task.gait != "none" else None)
    elif name == "walk" and task.gait != "none":
        _gait_fits(task)(built, refuse=True)
    if name == "walk" and task.healthy_z is None and built.standing_height < MIN_STANDING_HEIGHT:
        raise RobotModelError(
            f"{path}: the base's origin is {built.standing_height:.3f} m above the floor in the start pose "
            "(at or below the feet, as a base_footprint link is), so walk cannot derive its healthy height "
            "range from it: set task.healthy_z: [LOW, HIGH] (metres) or root the model at its trunk"
        )
    if built.model.nu == 0:
        raise RobotModelError(f"{path}: no actuator and no joint to drive: nothing for a policy to move")
    return built


def _finish(model, path, name, start, base, effector, added_floor) -> TaskModel:
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    for j in range(model.njnt):
        values = start.get(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or "")
        if values is not None:
            adr = model.jnt_qposadr[j]
            qpos[adr : adr + len(values)] = values
    target_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TARGET_BODY)
    base_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, base) if base is not None else 1
    robot = _subtree_ids(model, base_id) if base is not None else set(range(1, model.nbody)) - {target_body}
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    geoms = np.flatnonzero(collides & np.isin(model.geom_bodyid, sorted(robot)))
    planes = np.flatnonzero((model.geom_type == _GEOM.mjGEOM_PLANE) & (model.geom_bodyid == 0))
    floor = int(planes[0]) if len(planes) else -1
    floor_z = float(model.geom_pos[floor, 2]) if floor >= 0 else 0.0
    built = TaskModel(model, str(path), name, qpos, floor_z, base_id, geoms)
    if name == "walk":
        free = next(j for j in range(model.njnt) if model.jnt_bodyid[j] == base_id)
        drop_onto_floor(model, data, qpos, free, floor_z, geoms)
        built.standing_height = float(qpos[model.jnt_qposadr[free] + 2] - floor_z)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    if name == "reach":
        built.end_effector = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, EFFECTOR_SITE)
        built.target = int(model.body_mocapid[target_body])
        ee_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, effector)
        chain, b = [], ee_body
        while b != 0:
            chain += [
                j for j in range(model.njnt) if model.jnt_bodyid[j] == b and int(model.jnt_type[j]) in MOVING_JOINTS
            ]
            b = int(model.body_parentid[b])
        built.chain = sorted(chain)
    if name != "walk" and added_floor and len(geoms):  # a fixed robot stands on the floor, or above it
        built.floor_z = min(0.0, lowest_point(model, data, geoms))
        model.geom_pos[floor, 2] = built.floor_z
    # model.qpos0 stays the file's: MuJoCo measures every hinge and slide from it (q - qpos0 is the
    # joint's displacement), so setting it to the start pose would move the robot's reference config.
    if len(robot):
        _place_camera(model, data, robot, base_id)
    return built


def task_robot(path: str | Path, task: WalkTask | ReachTask, kind: str | None = None) -> RobotModel:
    """The robot as the task's environment sees it: its actuators are the env's actions, in order."""
    return robot_of(build(path, task, kind))


def default_forward_weight(built: TaskModel) -> float:
    """walk's forward_weight where the spec gives none: 1 per standing height for PD servos around a
    standing pose (walking one's own height per second pays as much as staying up), Ant-v5's 1 per m/s
    for motors and a model's own actuators."""
    if built.default_pose is None:
        return 1.0
    # The floor on the height keeps a base whose origin sits near its feet (healthy_z given) from a huge weight.
    return 1.0 / max(built.standing_height, 0.1)


def actuation_notes(built: TaskModel, task_fields: dict | None = None) -> list[str]:
    """What bsn chose to drive a walk robot with, in words (`bsn suggest` writes them as comments);
    `task_fields`, walk's parameters the spec sets, go into the line that shows how to set the pose."""
    model = built.model
    if built.default_pose is None:
        kind = "torque motors" if (model.actuator_biastype == 0).all() else "actuators"
        return [f"walk drives {model.nu} {kind}: the model's own, or bsn's for task.actuation: torque"]
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(j)) for j in model.actuator_trnid[:, 0]]
    kp = -float(model.actuator_biasprm[0, 1])
    half = float(model.actuator_gainprm[0, 0]) / kp  # the action scale
    pose = ", ".join(f"{n}: {a:.3g}" for n, a in zip(names, built.default_pose, strict=True))
    fields = "".join(f"{k}: {v}, " for k, v in (task_fields or {}).items())
    return [
        f"walk: actuation position (the model has no actuators): a PD servo per joint, kp {kp:.3g}, "
        f"kv {-model.actuator_biasprm[0, 2]:.3g}, targets = standing pose {'+ gait ' if built.gait else ''}+- {half:.3g} rad",
        f"standing pose from {built.standing_source}, base {built.standing_height:.3f} m above the floor; "
        f"forward reward {default_forward_weight(built):.3g} per m/s by default (1 per standing height)",
        f"(to set it: task: {{name: walk, {fields}default_pose: {{{pose}}}}})",
    ]


def robot_of(built: TaskModel) -> RobotModel:
    """`task_robot` of an already built task model."""
    from bsn.robots.mujoco_model import robot_from_mjmodel

    robot = robot_from_mjmodel(built.model, built.source)
    robot.bodies = [b for b in robot.bodies if b.name != TARGET_BODY]
    return robot
