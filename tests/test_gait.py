"""walk's trot generator (bsn/tasks/gait.py): the lift it solves, the gait it makes, what the policy sees."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pydantic import ValidationError

import bsn.tasks  # noqa: F401  (registers bsn/Walk-v0)
from bsn.errors import RobotModelError
from bsn.spec.tasks import WalkTask
from bsn.tasks.model import build
from bsn.training import envs
from conftest import ROOT

QUADRUPED = ROOT / "examples" / "new_robot" / "quadruped.urdf"


def trotting(**params):
    return gym.make("bsn/Walk-v0", model=str(QUADRUPED), gait="trot", **params)


@pytest.mark.parametrize(("lift", "stride"), [(0.15, 0.0), (0.3, 0.0), (0.15, 0.2)])
def test_the_solved_angles_put_each_sole_where_the_cycle_sends_it(lift, stride):
    """Up along world z as the settled (slightly tilted) base sees it, ahead along its levelled x axis."""
    built = build(QUADRUPED, WalkTask(gait="trot", gait_lift=lift, gait_stride=stride))
    gait, model = built.gait, built.model
    data = mujoco.MjData(model)
    standing = built.start_qpos[built.servo_qpos]

    def sole_in_base(geom: int, offsets: np.ndarray) -> np.ndarray:
        data.qpos[:] = built.start_qpos
        data.qpos[built.servo_qpos] = standing + offsets
        mujoco.mj_kinematics(model, data)
        return data.xmat[built.base].reshape(3, 3).T @ (data.geom_xpos[geom] - data.xpos[built.base])

    assert gait.lift == pytest.approx(lift * built.standing_height)
    assert gait.stride == pytest.approx(stride * built.standing_height)
    data.qpos[:] = built.start_qpos
    mujoco.mj_kinematics(model, data)
    up = data.xmat[built.base].reshape(3, 3).T @ np.array([0.0, 0.0, 1.0])
    ahead = np.array([1.0, 0.0, 0.0]) - up * up[0]
    ahead /= np.linalg.norm(ahead)
    assert up[2] > 0.99
    cycle = gait.angles.shape[1]
    for f, geoms in enumerate(built.feet):
        sole = int(geoms[0])  # the fixture's feet are one sphere each
        start = sole_in_base(sole, np.zeros(model.nu))
        for j in range(cycle):
            psi = 2 * np.pi * j / cycle
            forward = -0.5 * gait.stride * np.cos(psi)
            height = gait.lift * max(0.0, np.sin(psi))
            expected = forward * ahead + height * up
            assert sole_in_base(sole, gait.angles[f, j]) - start == pytest.approx(expected, abs=1e-4), (f, j)
        assert np.count_nonzero(gait.angles[f, cycle // 4]) == 2  # only the foot's own leg (two joints) moves
    # between the solved points the offsets interpolate: at a quarter cycle FR and RL are at their rows,
    # a twentieth of a point later a twentieth of the way to the next
    t = gait.period / 4
    assert gait.offsets(t) == pytest.approx(
        gait.angles[0, cycle // 4]
        + gait.angles[3, cycle // 4]
        + gait.angles[1, 3 * cycle // 4]
        + gait.angles[2, 3 * cycle // 4]
    )
    later = t + 0.05 * gait.period / cycle
    rows = [(0, cycle // 4), (3, cycle // 4), (1, 3 * cycle // 4), (2, 3 * cycle // 4)]
    mixed = sum(0.95 * gait.angles[f, j] + 0.05 * gait.angles[f, (j + 1) % cycle] for f, j in rows)
    assert gait.offsets(later) == pytest.approx(mixed)


def test_a_lift_beyond_the_legs_reach_is_refused():
    with pytest.raises(
        RobotModelError, match=r"cannot reach 0\.\d+ m above and .*m ahead of its standing place.*lower task.gait_lift"
    ):
        build(QUADRUPED, WalkTask(gait="trot", gait_lift=1.0))


def test_with_zero_action_the_robot_trots_in_place_in_diagonal_pairs_for_a_whole_episode():
    env = trotting(reset_noise=0.0)
    walk = env.unwrapped
    assert walk._gait.phases.tolist() == [0.0, np.pi, np.pi, 0.0]  # FR, FL, RR, RL: FR with RL, FL with RR
    env.reset(seed=0)
    down, heights = [], []
    for _ in range(1000):
        _, _, terminated, truncated, _ = env.step(walk._centre)
        assert not terminated
        down.append(walk.feet_in_contact())
        heights.append(walk.data.qpos[2] - walk.built.floor_z)
    assert truncated  # the whole episode, upright and at its height
    down = np.array(down, dtype=float)
    assert (down.mean(axis=0) < 0.8).all() and (down.mean(axis=0) > 0.3).all()  # every foot swings, every foot stands
    corr = np.corrcoef(down[100:].T)
    assert corr[0, 3] > 0.8 and corr[1, 2] > 0.8  # the diagonals move together
    assert corr[0, 1] < -0.5 and corr[2, 3] < -0.5  # and against each other
    assert min(heights[100:]) > 0.8 * walk.built.standing_height


def test_the_generator_moves_the_set_points_and_the_actions_add_to_it():
    env = trotting(reset_noise=0.0, default_pose={f"{leg}_calf_joint": 0.5 for leg in ("FR", "FL", "RR", "RL")})
    walk = env.unwrapped
    env.reset(seed=0)
    gait, model = walk._gait, walk.model
    quarter = gait.period / 4  # FR and RL at the top of their swing, FL and RR on the floor
    while walk.data.time + walk.dt <= quarter + 1e-9:
        env.step(walk._centre)
    walk.simulate(walk._centre)
    t = walk.data.time - model.opt.timestep  # the last substep's set point
    kp = -model.actuator_biasprm[:, 1]
    set_point = model.actuator_biasprm[:, 0] / kp
    assert set_point == pytest.approx(walk.built.default_pose + gait.offsets(t))
    assert gait.heights(quarter) == pytest.approx([gait.lift, 0, 0, gait.lift])
    # an action of +1 moves the target by the action scale on top of the generator's set point
    force = model.actuator_gainprm[:, 0] * 1.0 + model.actuator_biasprm[:, 0]
    assert force / kp == pytest.approx(set_point + walk.params.action_scale)


def test_the_observation_ends_with_the_gait_clock_and_passes_check_env():
    env = trotting()
    plain = gym.make("bsn/Walk-v0", model=str(QUADRUPED))
    obs, _ = env.reset(seed=0)
    assert obs.shape[0] == plain.reset(seed=0)[0].shape[0] + 2
    assert obs[-2:] == pytest.approx([0.0, 1.0])
    for _ in range(3):
        obs = env.step(env.unwrapped._centre)[0]
    angle = 2 * np.pi * env.unwrapped.data.time / env.unwrapped._gait.period
    assert obs[-2:] == pytest.approx([np.sin(angle), np.cos(angle)])
    check_env(trotting().unwrapped, skip_render_check=True)


def test_a_resumed_episode_trots_on_exactly():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.5, 0.5, (40, 8))
    env = trotting(reset_noise=0.0)
    walk = env.unwrapped
    env.reset(seed=1)
    for a in actions[:20]:
        env.step(walk._centre + walk._half_range * a)
    state = envs.snapshot(env)
    expected = [env.step(walk._centre + walk._half_range * a)[0] for a in actions[20:]]
    fresh = trotting(reset_noise=0.0)
    fresh.reset(seed=99)
    assert envs.restore(fresh, state)
    got = [fresh.step(walk._centre + walk._half_range * a)[0] for a in actions[20:]]
    assert all(np.array_equal(g, e) for g, e in zip(got, expected, strict=True))


PUBLIC = ROOT / "examples" / "new_robot" / "public"


@pytest.mark.parametrize("robot", ["go1", "spot", "dm_quadruped"])
def test_public_quadrupeds_trot_in_place_at_zero_action(robot):
    """Go1 (12.7 kg), Spot (about 50 kg) and dm_control's quadruped (107 kg, its legs' joints coupled by
    tendons) from bare description files (make_bare_models.py makes them;
    skipped where it has not run): up and upright for the whole episode, every foot swinging."""
    model = PUBLIC / f"{robot}.xml"
    if not model.is_file():
        pytest.skip(f"{model} not made (scripts/fetch_robot_models.sh, then make_bare_models.py)")
    env = gym.make("bsn/Walk-v0", model=str(model), gait="trot")
    walk = env.unwrapped
    env.reset(seed=0)
    down = []
    for _ in range(1000):
        _, _, terminated, truncated, _ = env.step(walk._centre)
        assert not terminated
        down.append(walk.feet_in_contact())
    assert truncated and walk.upright() > 0.95
    share = np.mean(down, axis=0)
    assert (share < 0.85).all() and (share > 0.3).all()


def test_a_gait_needs_servos_and_two_or_four_feet_and_sane_values():
    with pytest.raises(RobotModelError, match="trot moves the PD servos' set points"):
        build(QUADRUPED, WalkTask(gait="trot", actuation="torque"))
    with pytest.raises(RobotModelError, match="trot needs 2 or 4 feet and found 3"):
        build(QUADRUPED, WalkTask(gait="trot", feet=["FR_foot", "FL_foot", "RR_foot"]))
    assert build(QUADRUPED, WalkTask(gait="trot", feet=["F._foot"])).gait.phases.tolist() == [0.0, np.pi]  # FR, FL
    with pytest.raises(RobotModelError, match="one foot left and one right"):
        build(QUADRUPED, WalkTask(gait="trot", feet=["FR_foot", "RR_foot"]))
    for bad in ({"gait": "gallop"}, {"gait_period": 0}, {"gait_lift": 1.5}):
        with pytest.raises(ValidationError):
            WalkTask(**bad)


def test_the_standing_search_goes_on_to_a_pose_the_gait_can_run_from(monkeypatch, tmp_path):
    """Spot stands on nearly straight legs in its clipped zero pose, where a stride cannot reach ahead: the
    search then takes the next candidate (a crouch) instead of refusing the robot. Shown on the fixture
    (its knees' ranges made lopsided, so that the candidates differ) with a generator that refuses the
    first pose it is built from, then with one that refuses every pose."""
    import bsn.tasks.gait as gait_module

    text = QUADRUPED.read_text()
    assert text.count('lower="-1.0" upper="1.0"') >= 4
    lopsided = tmp_path / "quadruped.urdf"
    lopsided.write_text(text.replace('lower="-1.0" upper="1.0"', 'lower="-1.8" upper="0.2"'))
    real = gait_module.TrotGenerator
    poses = []

    def refuse_the_first(built, *args):
        poses.append(built.default_pose.copy())
        if len(poses) == 1:
            raise RobotModelError(f"{built.source}: task.gait: foot 'FR_foot' cannot reach its stride")
        return real(built, *args)

    monkeypatch.setattr(gait_module, "TrotGenerator", refuse_the_first)
    built = build(lopsided, WalkTask(gait="trot", gait_stride=0.2))
    assert len(poses) == 2 and not np.allclose(poses[0], poses[1])
    assert built.default_pose == pytest.approx(poses[1]) and "moved 25% of the way" in built.standing_source
    assert isinstance(built.gait, real)

    def refuse_all(built, *args):
        raise RobotModelError(f"{built.source}: task.gait: foot 'FR_foot' cannot reach its stride")

    monkeypatch.setattr(gait_module, "TrotGenerator", refuse_all)
    with pytest.raises(
        RobotModelError, match=r"no standing pose .* stands, but foot 'FR_foot' cannot reach its stride"
    ):
        build(lopsided, WalkTask(gait="trot", gait_stride=0.2))
