"""Robots from model files as training environments (bsn.tasks): walk and reach."""

import json
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pydantic import ValidationError
from typer.testing import CliRunner

import bsn
import bsn.tasks  # registers bsn/Walk-v0 and bsn/Reach-v0
from bsn.errors import RobotModelError
from bsn.graph.suggest import suggest
from bsn.robots.urdf_model import load_urdf
from bsn.spec.tasks import ReachTask, WalkTask
from bsn.tasks.model import build, lowest_point
from bsn.tasks.walk import speed_band
from bsn.training import envs
from bsn_cli.main import app
from conftest import FIXTURES, ROOT

EXAMPLES = ROOT / "examples" / "new_robot"
QUADRUPED, ARM = EXAMPLES / "quadruped.urdf", EXAMPLES / "arm.urdf"
runner = CliRunner()

# Tiny networks and a short warm-up: a few hundred steps train in seconds.
TINY_TRAIN = (
    "policy: {hidden: [32, 32]}\n"
    "train: {random_steps: 100, learning_starts: 100, batch_size: 32, eval_every: 150, eval_episodes: 1}\n"
)


def suggested_tiny(robot: Path, task: str, tmp_path: Path) -> str:
    """`bsn suggest --task`'s spec for robot, trained with TINY_TRAIN's settings instead of its own train line."""
    text = suggest(urdf=robot, task=task, relative_to=tmp_path)
    return re.sub(r"^train: .*\n", "", text, flags=re.MULTILINE) + TINY_TRAIN


def quadruped(**params):
    """The fixture quadruped with torque motors (Ant-v5's layout): what most walk tests check."""
    return gym.make("bsn/Walk-v0", model=str(QUADRUPED), actuation="torque", **params)


# -- walk --------------------------------------------------------------------------------------


def test_walk_is_a_proper_gymnasium_env():
    env = quadruped()
    check_env(env.unwrapped, skip_render_check=True)  # rendering: test_render_video_and_still
    model = env.unwrapped.model
    # A motor per actuated joint in the URDF's order, gear = the joint's effort, control range [-1, 1].
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    assert names == [a.target for a in load_urdf(QUADRUPED).actuators]
    assert list(model.actuator_gear[:3, 0]) == [20, 25, 20]  # thigh, calf, thigh
    assert env.action_space.shape == (8,) and (env.action_space.low == -1).all()
    assert env.observation_space.shape == (model.nq - 2 + model.nv,)  # qpos without the base's x, y
    assert env.spec.max_episode_steps == 1000 and env.unwrapped.dt == pytest.approx(0.05)  # as Ant-v5
    first, second = quadruped().reset(seed=3)[0], quadruped().reset(seed=3)[0]
    assert np.array_equal(first, second) and not np.array_equal(first, quadruped().reset(seed=4)[0])


def test_walk_starts_on_the_floor_and_defines_healthy_from_standing_height():
    env = quadruped()
    walk = env.unwrapped
    assert walk.built.standing_height == pytest.approx(0.393, abs=0.002)  # hip height of the bent-knee stance
    assert walk.healthy_z == pytest.approx((0.5 * 0.393, 2 * 0.393), abs=0.002)
    for seed in range(3):  # the reset noise moves the joints; the robot is dropped again
        env.reset(seed=seed)
        mujoco.mj_kinematics(walk.model, walk.data)
        assert lowest_point(walk.model, walk.data, walk.built.robot_geoms) == pytest.approx(0.0, abs=1e-9)
    custom = quadruped(healthy_z=(0.1, 0.5)).unwrapped
    custom.reset(seed=0)
    assert custom.healthy_z == (0.1, 0.5)


def test_walk_reward_and_termination():
    env = quadruped()
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.full(8, 0.5, dtype=np.float32))
    assert not terminated and not truncated
    assert info["reward_ctrl"] == pytest.approx(-0.05 * 8 * 0.25)  # ctrl_cost_weight * sum(a^2)
    assert reward == pytest.approx(info["reward_forward"] + 1.0 + info["reward_ctrl"])
    assert info["reward_forward"] == pytest.approx(info["x_velocity"])
    walk = env.unwrapped
    qpos, qvel = walk.data.qpos.copy(), walk.data.qvel.copy()
    qpos[3:7] = [0, 1, 0, 0]  # upside down at a healthy height
    walk.set_state(qpos, qvel)
    assert walk.upright() == pytest.approx(-1.0) and not walk.is_healthy
    _, reward, terminated, _, info = env.step(np.zeros(8, dtype=np.float32))
    assert terminated and info["reward_survive"] == 0
    qpos[3:7], qpos[2] = [1, 0, 0, 0], 0.05  # upright but lying on the floor
    walk.set_state(qpos, qvel)
    assert not walk.is_healthy


def test_mjcf_walk_keeps_its_actuators_floor_and_free_joint():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fixture's mesh file is missing, on purpose
        env = gym.make("bsn/Walk-v0", model=str(FIXTURES / "quadruped_meshes.xml"))
    model = env.unwrapped.model
    assert model.nu == 8 and list(env.action_space.low[:2]) == [-0.8, -1.5]  # its position actuators
    assert int((model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE).sum()) == 1  # its own floor, no second one
    assert model.njnt == 9 and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, 0) == "root"
    env.reset(seed=0)
    assert env.step(np.zeros(8, dtype=np.float32))[1] > 0  # standing still: the healthy reward


def test_mjcf_without_free_joint_or_actuators_gets_both(tmp_path):
    path = tmp_path / "biped.xml"
    path.write_text("""<mujoco><worldbody><body name="pelvis" pos="0 0 1"><geom type="sphere" size="0.1"/>
      <body name="thigh"><joint name="hip" axis="0 1 0" range="-1 1"/><geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04"/>
      </body></body></worldbody>
      <keyframe><key qpos="0.3"/></keyframe></mujoco>""")
    env = gym.make("bsn/Walk-v0", model=str(path), default_effort=7.0, actuation="torque")
    model = env.unwrapped.model
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and model.nu == 1 and model.actuator_gear[0, 0] == 7.0
    start = env.unwrapped.built.start_qpos
    assert start[7] == pytest.approx(0.3)  # the keyframe's hip angle, the base dropped to the floor:
    assert start[2] == pytest.approx(0.4 * np.cos(0.3) + 0.04)  # the capsule's tip touches it


def test_walk_forward_reward_is_the_base_displacement_over_the_control_step():
    env = quadruped()
    env.reset(seed=1)
    walk = env.unwrapped
    before = walk.data.qpos[:2].copy()
    _, _, _, _, info = env.step(np.zeros(8, dtype=np.float32))
    moved = walk.data.qpos[:2] - before
    assert walk.dt == pytest.approx(walk.frame_skip * walk.model.opt.timestep) and walk.frame_skip > 1
    assert info["x_velocity"] == pytest.approx(moved[0] / walk.dt) and moved[0] != 0
    assert (info["x_position"], info["y_position"]) == tuple(walk.data.qpos[:2])
    double = quadruped(forward_weight=2.0)
    double.reset(seed=1)
    info2 = double.step(np.zeros(8, dtype=np.float32))[4]
    assert info2["reward_forward"] == pytest.approx(2 * info2["x_velocity"]) and info2["x_velocity"] == pytest.approx(
        info["x_velocity"]
    )


def test_walk_observation_is_qpos_without_x_and_y_then_qvel():
    env = quadruped()
    obs, _ = env.reset(seed=2)
    data = env.unwrapped.data
    assert np.array_equal(obs, np.concatenate([data.qpos[2:], data.qvel]))
    obs = env.step(np.full(8, 0.3, dtype=np.float32))[0]
    assert np.array_equal(obs, np.concatenate([data.qpos[2:], data.qvel]))


def test_walk_healthy_range_has_two_ends_and_the_flag_to_ignore_it():
    walk = quadruped().unwrapped
    walk.reset(seed=0)
    low, high = walk.healthy_z
    qpos, qvel = walk.data.qpos.copy(), walk.data.qvel.copy()
    for height, healthy in ((low - 0.01, False), (low + 0.01, True), (high - 0.01, True), (high + 0.01, False)):
        qpos[2] = walk.built.floor_z + height
        walk.set_state(qpos, qvel)
        assert walk.is_healthy is healthy, height
    keep_going = quadruped(terminate_when_unhealthy=False)
    keep_going.reset(seed=0)
    inner = keep_going.unwrapped
    qpos = inner.data.qpos.copy()
    qpos[2] = high + 0.5
    inner.set_state(qpos, inner.data.qvel)
    _, reward, terminated, _, info = keep_going.step(np.zeros(8, dtype=np.float32))
    assert not terminated and info["reward_survive"] == 0


def test_a_diverged_step_ends_the_episode_without_reward():
    env = quadruped()
    env.reset(seed=0)
    walk = env.unwrapped
    qpos, qvel = walk.data.qpos.copy(), walk.data.qvel.copy()
    qpos[0] = -5.0  # far behind the start: MuJoCo's reset to the start pose would be a +5 m jump
    qvel[6:] = 1e12  # joint speeds no integrator survives
    walk.set_state(qpos, qvel)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # MuJoCo's own warning about the instability
        _, reward, terminated, _, info = env.step(np.zeros(8, dtype=np.float32))
    assert terminated and info["x_velocity"] == 0 and info["reward_survive"] == 0
    assert reward == pytest.approx(info["reward_ctrl"])
    assert info["x_position"] == -5.0  # where it was, not qpos0's place: an evaluation's distance stays honest


def test_a_base_at_foot_level_is_refused_for_walk_unless_healthy_z_is_given(tmp_path):
    path = tmp_path / "footprint.urdf"
    path.write_text(
        """<robot name="r"><link name="base_footprint"/>
        <link name="trunk"><collision><geometry><box size="0.3 0.2 0.1"/></geometry></collision>
        <inertial><mass value="2"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="mount" type="fixed"><parent link="base_footprint"/><child link="trunk"/><origin xyz="0 0 0.3"/></joint>
        <link name="leg"><collision><origin xyz="0 0 -0.15"/><geometry><cylinder radius="0.02" length="0.3"/></geometry></collision>
        <inertial><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="hip" type="revolute"><parent link="trunk"/><child link="leg"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="5" velocity="5"/></joint></robot>"""
    )
    with pytest.raises(RobotModelError, match=r"footprint.urdf: the base's origin is -?0.0\d\d m above the floor"):
        build(path, WalkTask(actuation="torque"))
    built = build(path, WalkTask(healthy_z=(0.0, 1.0), actuation="torque"))
    assert built.model.nu == 1


def test_mjcf_with_unnamed_joints_keeps_its_keyframe_and_gets_a_motor_per_joint(tmp_path):
    path = tmp_path / "anon.xml"
    path.write_text("""<mujoco><worldbody><body pos="0 0 1"><freejoint/><geom type="sphere" size="0.1"/>
      <body><joint axis="0 1 0" range="-1 1"/><geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04"/>
      <body pos="0 0 -0.4"><joint axis="0 1 0" range="-1 1"/><geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.04"/>
      </body></body></body></worldbody>
      <keyframe><key qpos="0 0 1 1 0 0 0 0.3 -0.5"/></keyframe></mujoco>""")
    built = build(path, WalkTask(actuation="torque"))
    assert built.model.nu == 2
    assert built.start_qpos[7:].tolist() == pytest.approx([0.3, -0.5])
    assert built.start_qpos[0] == 0 and built.start_qpos[3:7].tolist() == [1, 0, 0, 0]


def test_walk_picks_the_robot_not_a_free_prop_as_its_base(tmp_path):
    path = tmp_path / "scene.xml"
    path.write_text("""<mujoco><worldbody>
      <body name="ball" pos="1 0 0.1"><freejoint/><geom type="sphere" size="0.1"/></body>
      <body name="torso" pos="0 0 1"><freejoint/><geom type="sphere" size="0.1"/>
        <body name="leg"><joint name="hip" axis="0 1 0" range="-1 1"/><geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04"/>
        </body></body></worldbody></mujoco>""")
    env = gym.make("bsn/Walk-v0", model=str(path))
    assert mujoco.mj_id2name(env.unwrapped.model, mujoco.mjtObj.mjOBJ_BODY, env.unwrapped.built.base) == "torso"
    _, info = env.reset(seed=0)
    assert info == {"x_position": 0.0, "y_position": 0.0}


# -- walk with PD position servos (the default for a model without actuators) -------------------


def bare_ant(tmp_path) -> Path:
    """Gymnasium's Ant-v5 MJCF as a bare description file: no actuators, no keyframe."""
    import xml.etree.ElementTree as ET

    from gymnasium.envs.mujoco import ant_v5

    source = Path(ant_v5.__file__).parent / "assets" / "ant.xml"
    root = ET.parse(source).getroot()
    for section in root.findall("actuator") + root.findall("keyframe"):
        root.remove(section)
    path = tmp_path / "ant_bare.xml"
    path.write_text(ET.tostring(root, encoding="unicode"))
    return path


def servo_torques(walk, action: np.ndarray, offset: float, velocity: float) -> np.ndarray:
    """The servos' torques with the joints `offset` rad from the standing pose, moving at `velocity` rad/s."""
    built = walk.built
    walk.data.qpos[built.servo_qpos] = built.default_pose + offset
    walk.data.qvel[built.servo_dof] = velocity
    walk.data.ctrl[:] = action
    mujoco.mj_forward(walk.model, walk.data)
    return walk.data.actuator_force.copy()


def hold(env, steps: int = 1000) -> tuple[int, float]:
    """Steps survived and return with zero action (the standing pose's targets) from a reset."""
    total, survived, done = 0.0, 0, False
    while survived < steps and not done:
        _, reward, terminated, truncated, _ = env.step(env.unwrapped._centre.astype(np.float32))
        total, survived, done = total + reward, survived + 1, terminated or truncated
    return survived, total


@pytest.mark.parametrize("robot", ["fixture quadruped", "Ant-v5's MJCF, bare"])
def test_pd_servos_hold_a_robot_standing_for_a_whole_episode(tmp_path, robot):
    path = QUADRUPED if robot == "fixture quadruped" else bare_ant(tmp_path)
    env = gym.make("bsn/Walk-v0", model=str(path))
    check_env(env.unwrapped, skip_render_check=True)
    walk = env.unwrapped
    model, built = walk.model, walk.built
    # Position servos: kp = 2 x weight x standing height, kv = 0.02 s x kp, target = pose + 0.25 rad x action,
    # the action in [-1, 1] (the scale is inside the actuator, so the policy's units do not depend on it).
    mass = model.body_subtreemass[built.base]
    assert (model.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE).all()
    assert model.actuator_ctrlrange == pytest.approx(np.tile([-1.0, 1.0], (model.nu, 1)))
    kp = 2 * mass * 9.81 * built.standing_height
    servo_torque = servo_torques(walk, action=np.linspace(-1, 1, model.nu), offset=0.01, velocity=0.3)
    target = built.default_pose + 0.25 * np.linspace(-1, 1, model.nu)
    q = walk.data.qpos[built.servo_qpos]
    expected = kp * (target - q) - 0.02 * kp * walk.data.qvel[built.servo_dof]
    limited = model.actuator_forcelimited.astype(bool)  # the effort limits, where the file gives them
    assert servo_torque == pytest.approx(
        np.where(limited, np.clip(expected, *model.actuator_forcerange.T), expected), rel=0.1
    )
    assert int(model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    if robot == "fixture quadruped":  # the URDF's effort limits bound the servos' torque
        assert model.actuator_forcerange[:3].tolist() == [[-20, 20], [-25, 25], [-20, 20]]
    for seed in range(2):
        env.reset(seed=seed)
        assert walk.is_healthy
        steps, total = hold(env)
        assert steps == 1000 and total == pytest.approx(1000, abs=5), (seed, steps, total)


def test_a_target_speed_pays_a_band_that_is_full_between_one_and_two_targets_and_half_for_standing_still():
    assert [speed_band(v, 0.5) for v in (-0.5, 0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0)] == pytest.approx(
        [0.0, 0.5, 0.75, 1.0, 1.0, 1.0, 0.5, 0.0]
    )
    band = gym.make("bsn/Walk-v0", model=str(QUADRUPED), target_speed=0.4, healthy_reward=0.0, ctrl_cost_weight=0.0)
    plain = gym.make("bsn/Walk-v0", model=str(QUADRUPED), healthy_reward=0.0, ctrl_cost_weight=0.0)
    assert band.unwrapped.forward_weight == 1.0  # the band's own scale, not 1 per standing height
    for env in (band, plain):
        env.reset(seed=0)
    for _ in range(20):
        action = band.action_space.sample()
        _, reward, *_, info = band.step(action)
        _, plain_reward, *_, plain_info = plain.step(action)
        assert info["x_velocity"] == pytest.approx(plain_info["x_velocity"])  # the same robot, paid differently
        assert reward == pytest.approx(speed_band(info["x_velocity"], 0.4))
        assert plain_reward == pytest.approx(plain.unwrapped.forward_weight * plain_info["x_velocity"])


def test_feet_are_the_ends_of_the_chains_below_the_base_and_touch_the_floor_when_standing():
    walk = gym.make("bsn/Walk-v0", model=str(QUADRUPED), air_time_weight=5.0).unwrapped
    names = [
        mujoco.mj_id2name(walk.model, mujoco.mjtObj.mjOBJ_BODY, int(walk.model.geom_bodyid[g[0]])) for g in walk._feet
    ]
    assert names == ["FR_foot", "FL_foot", "RR_foot", "RL_foot"]
    walk.reset(seed=0)
    paid = []
    for _ in range(1000):  # standing at zero action: every foot stays down (contact flicker filtered)
        *_, info = walk.step(walk._centre)
        paid.append(info["reward_air_time"])
        assert walk.feet_in_contact().sum() >= 3
    assert paid == [0.0] * 1000


def test_named_feet_replace_the_chain_ends_and_a_bad_name_is_refused_where_it_enters():
    def body_names(walk):
        return [
            mujoco.mj_id2name(walk.model, mujoco.mjtObj.mjOBJ_BODY, int(walk.model.geom_bodyid[g[0]]))
            for g in walk._feet
        ]

    front = gym.make("bsn/Walk-v0", model=str(QUADRUPED), air_time_weight=5.0, feet=["F._foot"]).unwrapped
    assert body_names(front) == ["FR_foot", "FL_foot"]
    # A body with a subtree: a calf counts with its foot's geoms, once, however many patterns name it.
    calves = gym.make("bsn/Walk-v0", model=str(QUADRUPED), feet=[".*_calf", "FR_calf"]).unwrapped
    assert len(calves._feet) == 4
    calf, foot = calves.built.feet[0], front.built.feet[0]
    assert set(foot.tolist()) < set(calf.tolist())  # the FR calf's own geoms and its foot's
    with pytest.raises(
        RobotModelError, match=r"task.feet: 'paw' matches no body below the base \(those are: .*FR_foot"
    ):
        build(QUADRUPED, WalkTask(feet=["paw"]))
    with pytest.raises(RobotModelError, match="not a regular expression"):
        build(QUADRUPED, WalkTask(feet=["foot("]))
    with pytest.raises(RobotModelError, match="'foot' matches no body"):  # whole names only
        build(QUADRUPED, WalkTask(feet=["foot"]))
    with pytest.raises(RobotModelError, match="body 'FR_foot' is part of foot 'FR_calf'; name one of them"):
        build(QUADRUPED, WalkTask(feet=[".*_calf", ".*_foot"]))
    with pytest.raises(ValidationError):
        WalkTask(feet=[])


def test_a_landing_pays_for_the_swing_beyond_the_threshold_up_to_the_cap(monkeypatch):
    walk = gym.make("bsn/Walk-v0", model=str(QUADRUPED), air_time_weight=5.0, air_time=(0.1, 0.5)).unwrapped
    walk.reset(seed=0)
    dt = walk.dt  # 0.05 s
    # foot 0: up for 1 step (filtered: no swing), down, up for 5 steps, down, up for 20 steps (beyond the cap),
    # down; the other feet stay down. Counted as legged_gym counts: the filter hides a swing's first step, the
    # landing step counts, so 5 steps up are paid 0.25 s.
    foot0 = [False] + [True] + [False] * 5 + [True] + [False] * 20 + [True, True]
    script = iter([np.array([f, True, True, True]) for f in foot0])
    monkeypatch.setattr(walk, "feet_in_contact", lambda: next(script))
    paid = [walk.step(walk._centre)[4]["reward_air_time"] for _ in foot0]
    expected = [0.0] * len(foot0)
    expected[7] = 5.0 * (5 * dt - 0.1)  # 0.25 s: 0.15 s beyond the threshold
    expected[28] = 5.0 * (0.5 - 0.1)  # 1 s, paid up to the cap
    assert dt == pytest.approx(0.05)
    assert paid == pytest.approx(expected)


def test_air_time_is_checked_where_it_enters():
    with pytest.raises(ValidationError, match="threshold < cap"):
        WalkTask(air_time=(0.5, 0.5))
    with pytest.raises(ValidationError):
        WalkTask(air_time_weight=-1)


def test_the_forward_weight_defaults_to_one_per_standing_height_under_servos_and_ants_one_per_m_s_else():
    servos = gym.make("bsn/Walk-v0", model=str(QUADRUPED)).unwrapped
    servos.reset(seed=0)
    assert servos.forward_weight == pytest.approx(1 / servos.built.standing_height)
    assert 2.0 < servos.forward_weight < 3.0  # the fixture stands 0.39 m tall
    info = servos.step(np.full(servos.model.nu, 0.5, dtype=np.float32))[4]
    assert info["x_velocity"] != 0 and info["reward_forward"] == pytest.approx(
        servos.forward_weight * info["x_velocity"]
    )
    assert quadruped().unwrapped.forward_weight == 1.0  # motors: Ant-v5's
    assert gym.make("bsn/Walk-v0", model=str(QUADRUPED), forward_weight=0.5).unwrapped.forward_weight == 0.5


def test_the_observation_is_legged_rls_with_the_pose_relative_to_standing():
    env = gym.make("bsn/Walk-v0", model=str(QUADRUPED))
    walk = env.unwrapped
    obs, _ = env.reset(seed=0)
    n = walk.model.nu
    assert obs.shape == (1 + 3 + 3 + 3 + 3 * n,)
    assert obs[0] == pytest.approx(walk.data.qpos[2] - walk.built.floor_z)
    assert obs[1:4] == pytest.approx([0, 0, -1], abs=0.05)  # gravity, nearly straight down in the base frame
    assert obs[10 : 10 + n] == pytest.approx(walk.data.qpos[7:] - walk.built.default_pose)
    assert obs[10 + n : 10 + 2 * n] == pytest.approx(walk.data.qvel[6:])
    assert (obs[10 + 2 * n :] == 0).all()  # no action yet
    action = np.linspace(-1, 1, n).astype(np.float32)
    obs = env.step(walk._centre + walk._half_range * action)[0]
    assert obs[10 + 2 * n :] == pytest.approx(action, abs=1e-6)  # the last action, in [-1, 1]
    qpos, qvel = walk.data.qpos.copy(), walk.data.qvel.copy()
    qpos[3:7] = [np.cos(0.2), np.sin(0.2), 0, 0]  # rolled by 0.4 rad
    qvel[:6] = [1.0, 0, 0, 0.5, 0, 0]
    walk.set_state(qpos, qvel)
    obs = walk._get_obs()
    assert obs[1:4] == pytest.approx([0, -np.sin(0.4), -np.cos(0.4)], abs=1e-9)
    assert obs[4:7] == pytest.approx([1.0, 0, 0]) and obs[7:10] == pytest.approx([0.5, 0, 0])


def test_a_given_default_pose_is_where_the_targets_centre(tmp_path):
    pose = {"FR_calf_joint": 0.2, "RL_thigh_joint": -0.1}
    walk = gym.make("bsn/Walk-v0", model=str(QUADRUPED), default_pose=pose, action_scale=0.1).unwrapped
    names = [mujoco.mj_id2name(walk.model, mujoco.mjtObj.mjOBJ_JOINT, int(j)) for j in walk.model.actuator_trnid[:, 0]]
    expected = np.array([pose.get(name, 0.0) for name in names])
    assert walk.built.default_pose == pytest.approx(expected)
    # At zero action the servos hold the pose; full action moves each target by the action scale, 0.1 rad.
    kp = -walk.model.actuator_biasprm[:, 1]
    assert servo_torques(walk, np.zeros(walk.model.nu), offset=0.0, velocity=0.0) == pytest.approx(0, abs=1e-9)
    torque = servo_torques(walk, np.ones(walk.model.nu), offset=0.0, velocity=0.0)
    assert torque == pytest.approx(np.minimum(0.1 * kp, walk.model.actuator_forcerange[:, 1]))  # URDF effort limits
    with pytest.raises(RobotModelError, match=r"default_pose: 'knee' is not a joint bsn drives \(those are: FR_thigh"):
        build(QUADRUPED, WalkTask(default_pose={"knee": 0.3}))
    with pytest.raises(RobotModelError, match="outside the joint's range"):
        build(QUADRUPED, WalkTask(default_pose={"FR_calf_joint": 9.0}))


def test_the_start_pose_is_the_physical_pose_that_was_settled_and_checked():
    """The start pose is where the search left the robot, in the file's joint coordinates: MuJoCo measures
    each hinge from model.qpos0, so bsn must not move qpos0 to the start pose (it once did: Go1 then
    started on straight legs, 8 cm above its settled crouch, with its knee range shifted by 1.1 rad)."""
    pose = {"FR_calf_joint": 0.5, "FL_calf_joint": 0.5, "RR_calf_joint": 0.5, "RL_calf_joint": 0.5}
    walk = gym.make("bsn/Walk-v0", model=str(QUADRUPED), default_pose=pose, reset_noise=0.0).unwrapped
    built = walk.built
    hinges = walk.model.jnt_qposadr[walk.model.actuator_trnid[:, 0]]
    assert walk.model.qpos0[hinges] == pytest.approx(0)  # the URDF's zero, as MuJoCo compiled it
    walk.reset(seed=0)
    assert walk.data.qpos == pytest.approx(built.start_qpos, abs=1e-9)
    assert walk.data.qpos[walk._base + 2] - built.floor_z == pytest.approx(built.standing_height, abs=1e-9)
    assert lowest_point(walk.model, walk.data, built.robot_geoms) == pytest.approx(built.floor_z, abs=1e-9)
    assert walk.data.qpos[built.servo_qpos] == pytest.approx(built.default_pose, abs=0.05)
    env = gym.make("bsn/Walk-v0", model=str(QUADRUPED), default_pose=pose)
    env.reset(seed=0)
    assert hold(env)[0] == 1000  # and it stands there, as the search checked


POGO = """<mujoco><compiler angle="{angle}"/><worldbody><body name="torso" pos="0 0 1"><freejoint/><geom type="sphere" size="0.1"/>
  <body><joint name="hip" axis="0 1 0" range="{range}"/><geom type="capsule" fromto="0 0 0 0.05 0 -0.4" size="0.04"/>
  </body></body></worldbody></mujoco>"""


def test_a_robot_that_cannot_stand_under_the_pd_hold_is_refused_with_what_was_tried(tmp_path):
    path = tmp_path / "pogo.xml"  # one leg, its foot off the hip's axis: it falls over from these poses
    path.write_text(POGO.format(angle="radian", range="-1.5 0.5"))
    with pytest.raises(RobotModelError) as err:
        build(path, WalkTask())
    message = str(err.value)
    assert message.startswith(f"{path}: no standing pose for walk from the zero pose clipped into range")
    # the zero pose, then 25% and 50% of the way to the range's middle (-0.5)
    assert [m.split("]")[0] for m in message.split("pose [")[1:]] == ["0.00", "-0.12", "-0.25"]
    assert "task.default_pose" in message and "task.actuation: torque" in message
    assert build(path, WalkTask(actuation="torque")).model.nu == 1  # torque motors do not need to stand
    path.write_text(POGO.format(angle="degree", range="-1 1"))  # zero is the middle already: one pose to try, said once
    with pytest.raises(RobotModelError) as err:
        build(path, WalkTask())
    assert str(err.value).count("pose [") == 1


STILT = """<mujoco><worldbody><body name="torso" pos="0 0 1.2"><freejoint/>
  <geom type="sphere" size="0.1" mass="10" pos="0.03 0 0"/>
  <body name="leg"><joint name="hip" axis="0 1 0" range="-1 1"/><geom type="capsule" fromto="0 0 0 0 0 -1" size="0.02" mass="0.5"/>
  <geom type="box" size="0.05 0.05 0.01" pos="0 0 -1" mass="0.5"/></body></body></worldbody></mujoco>"""


def test_a_robot_that_only_topples_slowly_is_refused_by_the_hold_from_rest(tmp_path, monkeypatch):
    """A 1 m stilt with its weight off-centre is still up after the 1 s hold and down before 3 s more, as a
    humanoid on straight legs (H1) is: only the second hold, from rest as an episode starts, tells."""
    import bsn.tasks.model as task_model

    path = tmp_path / "stilt.xml"
    path.write_text(STILT)
    with pytest.raises(RobotModelError, match="3 s after a restart from where it had come to rest"):
        build(path, WalkTask(stiffness=5000))
    monkeypatch.setattr(task_model, "CHECK_SECONDS", 1e-9)  # the first hold alone lets it through
    assert build(path, WalkTask(stiffness=5000)).standing_source == "the zero pose clipped into range"


def test_a_model_with_its_own_actuators_keeps_them_and_refuses_an_actuation(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fixture's mesh file is missing, on purpose
        with pytest.raises(RobotModelError, match="has 8 actuators of its own, which walk keeps"):
            build(FIXTURES / "quadruped_meshes.xml", WalkTask(actuation="position"))


# -- reach -------------------------------------------------------------------------------------


def test_reach_is_a_proper_gymnasium_env_with_reachable_targets():
    env = gym.make("bsn/Reach-v0", model=str(ARM))
    check_env(env.unwrapped, skip_render_check=True)
    reach = env.unwrapped
    assert reach.model.nq == 4 and reach.model.nu == 4  # a fixed base: no free joint
    assert env.observation_space.shape == (4 + 4 + 3 + 3,) and env.spec.max_episode_steps == 100
    effector_body = reach.model.site_bodyid[reach.built.end_effector]
    assert mujoco.mj_id2name(reach.model, mujoco.mjtObj.mjOBJ_BODY, effector_body) == "tool"  # the longest chain's end
    target = mujoco.mj_name2id(reach.model, mujoco.mjtObj.mjOBJ_BODY, "bsn_target")
    assert (np.delete(reach.model.body_gravcomp, [0, target]) == 1).all()
    shoulder = np.array([0, 0, 0.15])
    targets = []
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        target = obs[8:11]
        assert np.linalg.norm(target - shoulder) <= 0.3 + 0.25 + 0.08 + 1e-6  # within the arm's reach
        assert target[2] >= reach.built.floor_z + 0.02
        targets.append(target)
    assert np.ptp(np.array(targets), axis=0).min() > 0.1  # spread out
    _, reward, terminated, _, info = env.step(np.ones(4, dtype=np.float32))
    assert not terminated
    assert reward == pytest.approx(-info["distance"] - 0.1 * 4)
    assert info["distance"] == pytest.approx(np.linalg.norm(reach._end_effector() - reach._target()))


def test_reach_distance_is_measured_where_the_step_left_the_arm_and_success_is_near():
    env = gym.make("bsn/Reach-v0", model=str(ARM))
    env.reset(seed=4)
    reach = env.unwrapped
    _, _, _, _, info = env.step(np.full(4, 0.7, dtype=np.float32))
    fresh = mujoco.MjData(reach.model)  # the arm's pose after the step, through a separate forward pass
    fresh.qpos[:], fresh.mocap_pos[:] = reach.data.qpos, reach.data.mocap_pos
    mujoco.mj_kinematics(reach.model, fresh)
    tip = fresh.site_xpos[reach.built.end_effector]
    assert info["distance"] == pytest.approx(float(np.linalg.norm(tip - fresh.mocap_pos[reach.built.target])))
    assert info["is_success"] is (info["distance"] <= reach.params.success_radius) and not info["is_success"]
    reach.data.mocap_pos[reach.built.target] = tip  # the target where the tool is: a success
    _, _, _, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert info["distance"] < reach.params.success_radius and info["is_success"]


def test_reach_end_effector_and_offset():
    env = gym.make("bsn/Reach-v0", model=str(ARM), end_effector="forearm", end_effector_offset=(0, 0, 0.25))
    reach = env.unwrapped
    reach.reset(seed=0)
    assert list(reach.built.chain) == [0, 1, 2]  # the wrist does not move the forearm
    hand = mujoco.mj_name2id(reach.model, mujoco.mjtObj.mjOBJ_BODY, "hand")
    assert reach._end_effector() == pytest.approx(reach.data.xpos[hand])  # the forearm's tip is the wrist


def test_mjcf_reach_keeps_its_actuators_and_fixes_the_base():
    built = build(FIXTURES / "arm_tendon.xml", ReachTask())
    model = built.model
    assert model.nu == 5 and int(mujoco.mjtJoint.mjJNT_FREE) not in model.jnt_type.tolist()  # the free joint is gone
    effector_body = model.site_bodyid[built.end_effector]
    assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, effector_body) == "lower"


def test_snapshot_restores_an_episode_exactly():
    """bsn's exact resume (bsn.training.envs.snapshot) covers the reach target (a mocap body)."""
    env = gym.make("bsn/Reach-v0", model=str(ARM))
    env.reset(seed=1)
    for _ in range(5):
        env.step(np.full(4, 0.3, dtype=np.float32))
    state = envs.snapshot(env)
    expected = [env.step(np.full(4, -0.2, dtype=np.float32))[0] for _ in range(3)]
    fresh = gym.make("bsn/Reach-v0", model=str(ARM))
    fresh.reset(seed=99)
    assert envs.restore(fresh, state)
    assert all(np.array_equal(fresh.step(np.full(4, -0.2, dtype=np.float32))[0], e) for e in expected)


def test_snapshot_restores_a_walk_episode_with_its_feet_clocks():
    """A resumed walk episode pays its next landings as the uninterrupted one does: the feet's air clocks
    are part of the snapshot (the simulator state alone would restart them at 0)."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (60, 8))
    env = gym.make("bsn/Walk-v0", model=str(QUADRUPED), air_time_weight=5.0, reset_noise=0.0)
    env.reset(seed=1)
    walk = env.unwrapped
    for a in actions[:30]:
        env.step(walk._centre + walk._half_range * 0.6 * a)
    state = envs.snapshot(env)
    expected = [env.step(walk._centre + walk._half_range * 0.6 * a)[4]["reward_air_time"] for a in actions[30:]]
    assert any(r != 0 for r in expected)  # landings happen in the part after the snapshot
    fresh = gym.make("bsn/Walk-v0", model=str(QUADRUPED), air_time_weight=5.0, reset_noise=0.0)
    fresh.reset(seed=99)
    assert envs.restore(fresh, state)
    got = [fresh.step(walk._centre + walk._half_range * 0.6 * a)[4]["reward_air_time"] for a in actions[30:]]
    assert got == expected


# -- meshes and bad models ---------------------------------------------------------------------

TETRA_OBJ = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
TETRA_STL = (
    "solid t\n"
    + "".join(
        f"facet normal 0 0 0\nouter loop\n{''.join(f'vertex {v}' + chr(10) for v in face)}endloop\nendfacet\n"
        for face in [
            ("0 0 0", "0 0.1 0", "0.1 0 0"),
            ("0 0 0", "0.1 0 0", "0 0 0.1"),
            ("0 0 0", "0 0 0.1", "0 0.1 0"),
            ("0.1 0 0", "0 0.1 0", "0 0 0.1"),
        ]
    )
    + "endsolid t\n"
)


def _mesh_robot(folder, filenames):
    links = "".join(
        f'<link name="l{i}"><collision><geometry><mesh filename="{f}"/></geometry></collision>'
        f'<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 0 else f"l{i - 1}"}"/><child link="l{i}"/>'
        f'<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="2" velocity="1"/></joint>'
        for i, f in enumerate(filenames)
    )
    path = folder / "urdf" / "robot.urdf"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f'<robot name="r"><link name="base"/>{links}</robot>')
    return path


def test_urdf_meshes_are_found_read_or_replaced(tmp_path):
    package = tmp_path / "my_robot_description"
    (package / "meshes").mkdir(parents=True)
    (package / "meshes" / "a.obj").write_text(TETRA_OBJ)
    (package / "meshes" / "b.stl").write_text(TETRA_STL)  # ASCII STL: MuJoCo cannot decode it, trimesh can
    path = _mesh_robot(package, ["package://my_robot_description/meshes/a.obj", "../meshes/b.stl", "gone.dae"])
    with pytest.warns(UserWarning, match=r"replaced by 1 cm spheres: gone.dae"):
        built = build(path, ReachTask())
    model = built.model
    assert model.nmesh == 2 and model.mesh_vertnum.tolist() == [4, 12]  # the STL: 4 triangles, corners unshared
    kinds = [int(model.geom_type[g]) for g in range(model.ngeom) if model.geom_bodyid[g] > 0 and model.geom_contype[g]]
    assert kinds == [mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_SPHERE]


WORLD_ROOTED = """<robot name="fixed"><link name="world"/><link name="base"><inertial><mass value="1"/>
<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="weld" type="fixed"><parent link="world"/><child link="base"/></joint></robot>"""
ZERO_AXIS = """<robot name="r"><link name="base"/><link name="l"><inertial><mass value="1"/>
<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j" type="revolute"><parent link="base"/><child link="l"/><axis xyz="0 0 0"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""
HINGED_TO_WORLD = """<mujoco><worldbody><body name="link"><joint name="pin" axis="0 1 0"/>
<geom type="capsule" fromto="0 0 0 0 0 1" size="0.05"/></body></worldbody></mujoco>"""
NO_JOINTS = (
    """<mujoco><worldbody><body name="block"><geom type="box" size="0.1 0.1 0.1"/></body></worldbody></mujoco>"""
)


@pytest.mark.parametrize(
    ("file", "text", "task", "message"),
    [
        ("fixed.urdf", WORLD_ROOTED, "walk", "no floating base for walk: the URDF's root link is 'world'"),
        (
            "pin.xml",
            HINGED_TO_WORLD,
            "walk",
            "no floating base for walk: body 'link' is attached to the world by joints pin (hinge)",
        ),
        ("block.xml", NO_JOINTS, "reach", "no chain for reach: no hinge or slide joint moves end effector 'block'"),
        ("axis.urdf", ZERO_AXIS, "walk", "MuJoCo cannot import this URDF: axis too small"),
        (
            "broken.urdf",
            "<robot name='x'><link name='a'></robot>",
            "walk",
            "cannot load URDF: Opening and ending tag mismatch",
        ),
    ],
)
def test_bad_models_name_the_file(tmp_path, file, text, task, message):
    path = tmp_path / file
    path.write_text(text)
    with pytest.raises(RobotModelError, match="^" + re.escape(f"{path}: {message}")):
        build(path, WalkTask() if task == "walk" else ReachTask())
    # The CLI: one line naming the file, exit 1, no traceback; training stops the same way.
    kind = "urdf" if file.endswith(".urdf") else "mjcf"
    result = runner.invoke(app, ["suggest", str(path), "--task", task])
    assert result.exit_code == 1 and str(path) in result.stderr and "Traceback" not in result.stderr
    spec = tmp_path / "spec.yaml"
    spec.write_text(f"name: bad\nrobot: {{{kind}: {file}, task: {task}}}\ntactics: [{{name: a, actuators: [0]}}]\n")
    result = runner.invoke(app, ["train", str(spec), "--steps", "10", "--no-progress"])
    assert result.exit_code == 1 and f"{file}:" in result.stderr and "Traceback" not in result.stderr


def test_unknown_end_effector_lists_the_bodies():
    with pytest.raises(RobotModelError, match="unknown end_effector body 'gripper'; bodies: base_link, turret"):
        build(ARM, ReachTask(end_effector="gripper"))


# -- the spec, suggest, validate, train --------------------------------------------------------


def test_suggest_task_writes_a_spec_whose_actuators_are_the_env_actions(tmp_path):
    text = suggest(urdf=QUADRUPED, task="walk", relative_to=tmp_path)
    residual = "task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}}"
    assert f"robot: {{urdf: {os.path.relpath(QUADRUPED, tmp_path)}, {residual}\ntrain: {{random_steps: 0}}\n" in text
    # What walk chose, as comments: the actuation and where the standing pose came from, and how to set it.
    assert re.search(
        r"# walk: actuation position \(the model has no actuators\): a PD servo per joint, kp 5\d\.\d, kv "
        r"1\.\d+, targets = standing pose \+ gait \+- 0.1 rad",
        text,
    )
    assert re.search(
        r"# gait: trot, the policy as a residual on it: the generator alone .* walks at least [2-7]\.\d m", text
    )
    assert "# standing pose from the zero pose clipped into range, base 0.39" in text
    assert (
        "task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1, default_pose: {FR_thigh_joint: 0," in text
    )
    (tmp_path / "q.yaml").write_text(text)
    graph = bsn.resolve(bsn.load_spec(tmp_path / "q.yaml"))
    env = envs.make_training_env(bsn.load_spec(tmp_path / "q.yaml"))
    model = env.unwrapped.model
    assert [a.label for a in graph.robot.actuators] == [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)
    ]
    assert list(graph.action_low) == list(env.action_space.low) and graph.node("hub").action_indices == (0, 2, 4, 6)
    result = runner.invoke(app, ["suggest", str(ARM), "--task", "reach", "-o", str(tmp_path / "arm.yaml")])
    assert result.exit_code == 0, result.stderr
    assert runner.invoke(app, ["validate", str(tmp_path / "arm.yaml")]).exit_code == 0
    result = runner.invoke(app, ["suggest", "Hopper-v5", "--task", "walk"])
    assert result.exit_code == 1 and "--task builds the environment for an MJCF or URDF robot" in result.stderr


def test_task_parameters_in_the_spec(write_spec):
    path = write_spec(f"""
        name: q
        robot:
          urdf: {QUADRUPED}
          task: {{name: walk, forward_weight: 2.5, healthy_z: [0.2, 0.6], max_episode_steps: 300}}
        tactics: [{{name: all, actuators: ["0..7"]}}]
    """)
    env = envs.make_training_env(bsn.load_spec(path))
    assert env.spec.max_episode_steps == 300 and env.unwrapped.params.forward_weight == 2.5
    env.reset(seed=0)
    assert env.unwrapped.healthy_z == (0.2, 0.6)
    bad = write_spec(path.read_text().replace("forward_weight", "forward_wieght"), "bad.yaml")
    result = runner.invoke(app, ["validate", str(bad)])
    assert result.exit_code == 1
    assert f"{bad}:4:22: robot.task.forward_wieght: unknown key 'forward_wieght'; allowed here: name," in result.stderr
    assert (
        "forward_weight, target_speed, air_time_weight, air_time, feet, healthy_reward" in result.stderr
        and "end_effector" not in result.stderr
    )
    schema = runner.invoke(app, ["schema"]).stdout
    assert "Reward per m/s of the base's forward (+x) velocity." in schema and "end_effector_offset" in schema


@pytest.mark.parametrize(("robot", "task"), [(QUADRUPED, "walk"), (ARM, "reach")])
def test_train_a_few_hundred_steps(tmp_path, robot, task):
    from bsn.training.trainer import train

    spec = tmp_path / f"{task}.yaml"
    spec.write_text(suggested_tiny(robot, task, tmp_path))
    result = train(spec, steps=300, run_dir=tmp_path / "run", threads=1, progress=False, log=lambda *_: None)
    assert result.step == 300 and [e["step"] for e in result.evaluations] == [150, 300]
    assert all(np.isfinite(e["mean"]) for e in result.evaluations)


def test_a_run_records_what_walk_derived_and_refuses_to_resume_where_the_code_now_derives_otherwise(
    tmp_path, monkeypatch
):
    from bsn.storage.run_dir import RunDir
    from bsn.training.trainer import TrainingError, resume, train

    spec = tmp_path / "walk.yaml"
    spec.write_text(suggested_tiny(QUADRUPED, "walk", tmp_path))
    quiet = {"progress": False, "log": lambda *_: None}
    asked = []
    stopped = train(
        spec,
        steps=300,
        run_dir=tmp_path / "run",
        threads=1,
        should_stop=lambda: len(asked.append(1) or asked) > 120,
        **quiet,
    )
    assert stopped.status == "interrupted"
    derived = RunDir(stopped.run_dir).config()["task_derived"]
    walk = gym.make("bsn/Walk-v0", model=str(QUADRUPED)).unwrapped
    assert derived["forward_weight"] == pytest.approx(walk.forward_weight) and derived["frame_skip"] == walk.frame_skip
    assert derived["stiffness"] > 0 and len(derived["default_pose"]) == walk.model.nu
    before = (tmp_path / "run" / "config.json").read_text()
    # A later bsn that derives the weight otherwise would change the reward mid-run: refused, run untouched.
    monkeypatch.setattr("bsn.tasks.walk.default_forward_weight", lambda built: 7.0)
    with pytest.raises(TrainingError, match=r"cannot resume exactly.*forward_weight .* when it started, 7.0 now"):
        resume(stopped.run_dir, **quiet)
    assert (tmp_path / "run" / "config.json").read_text() == before
    monkeypatch.undo()
    # A run made before bsn recorded this (and before 046f85e stopped moving qpos0) trained a shifted robot.
    config = json.loads(before)
    (tmp_path / "run" / "config.json").write_text(json.dumps({k: v for k, v in config.items() if k != "task_derived"}))
    with pytest.raises(TrainingError, match="trained before commit 046f85e"):
        resume(stopped.run_dir, **quiet)
    (tmp_path / "run" / "config.json").write_text(before)
    assert resume(stopped.run_dir, should_stop=lambda: False, **quiet).step == 300


def test_which_robots_the_qpos0_defect_shifted_and_how_recorded_task_values_compare():
    from bsn.training.trainer import derived_changes

    assert gym.make("bsn/Walk-v0", model=str(QUADRUPED)).unwrapped.shifted_before_046f85e()  # settled pose off zero
    assert not quadruped().unwrapped.shifted_before_046f85e()  # motors from the zero pose: qpos0 was the start
    recorded = {"joint_reference": "file", "frame_skip": 10, "forward_weight": 2.5, "healthy_z": [0.2, 0.8], "x": None}
    assert derived_changes(recorded, {**recorded, "forward_weight": 2.5 * (1 + 1e-8), "new_key": 1}) == ""
    changed = derived_changes(recorded, {**recorded, "healthy_z": [0.2, 0.9], "frame_skip": 12, "x": 1.0})
    assert changed.count("when it started") == 3 and "healthy_z [0.2, 0.8] when it started, [0.2, 0.9] now" in changed
    assert derived_changes(recorded, {}).count("None now") == 4  # "x" was None and is None: not a change
    assert derived_changes(None, recorded) == ""


def test_render_video_and_still(tmp_path):
    """rgb_array rendering, `bsn draw --render` and `bsn eval --video` for a URDF robot (offscreen EGL)."""
    from bsn.training.trainer import train

    spec = tmp_path / "quadruped.yaml"
    spec.write_text(suggested_tiny(QUADRUPED, "walk", tmp_path))
    train(spec, steps=150, run_dir=tmp_path / "run", threads=1, progress=False, log=lambda *_: None)
    script = (
        "import gymnasium as gym, bsn.tasks\n"
        f"env = gym.make('bsn/Walk-v0', model={str(QUADRUPED)!r}, render_mode='rgb_array', width=64, height=48)\n"
        "env.reset(seed=0)\nframe = env.render()\nprint(frame.shape, frame.dtype, frame.std() > 1)\n"
    )
    environ = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    frame = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=environ)
    if frame.returncode != 0 and ("EGL" in frame.stderr or "OpenGL" in frame.stderr):
        pytest.skip(f"no offscreen GL here: {frame.stderr[-300:]}")
    assert frame.stdout.strip() == "(48, 64, 3) uint8 True", frame.stderr
    cli = [sys.executable, "-m", "bsn_cli.main"]
    still = subprocess.run(
        [*cli, "draw", str(spec), "--render", "-o", str(tmp_path / "q.png")], capture_output=True, text=True
    )
    assert still.returncode == 0, still.stderr
    video = subprocess.run(
        [*cli, "eval", str(tmp_path / "run"), "--episodes", "1", "--video", str(tmp_path / "q.gif")],
        capture_output=True,
        text=True,
    )
    assert video.returncode == 0, video.stderr
    assert (tmp_path / "q.png").stat().st_size > 10_000 and (tmp_path / "q.gif").stat().st_size > 1000


def test_the_still_of_bsn_draw_render_shows_the_settled_standing_pose(tmp_path):
    """`bsn draw --render` draws a task's robot in its start pose (the standing pose the search settled
    on the floor), not in qpos0, the file's zero pose."""
    from bsn.runs.video import scene_for

    (tmp_path / "walk.yaml").write_text(suggest(urdf=QUADRUPED, task="walk", relative_to=tmp_path))
    spec = bsn.load_spec(tmp_path / "walk.yaml")
    model, pose = scene_for(spec)
    built = build(QUADRUPED, spec.robot.task)  # the suggested task (the residual trot for this robot)
    assert pose == pytest.approx(built.start_qpos)
    assert pose[built.servo_qpos] == pytest.approx(built.default_pose, abs=0.05)  # held near its targets
    assert pose[2] - built.floor_z == pytest.approx(built.standing_height)
    assert model.qpos0[2] != pytest.approx(pose[2])  # a fresh MjData's pose is not it: render_still is given it
