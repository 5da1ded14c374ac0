"""The walk task `bsn suggest --task walk` writes (bsn/tasks/suggested.py): the residual trot where the
trot generator alone keeps the robot up, plain PD targets where it cannot run or the robot falls."""

from __future__ import annotations

import gymnasium
import pytest

import bsn
import bsn.tasks.suggested as suggested
from bsn.graph.suggest import suggest
from bsn.spec.tasks import WalkTask
from bsn.tasks.model import build
from conftest import ROOT

QUADRUPED = ROOT / "examples" / "new_robot" / "quadruped.urdf"
ANT = f"{gymnasium.__path__[0]}/envs/mujoco/assets/ant.xml"


def test_a_quadruped_whose_generator_walks_gets_the_residual_trot_and_no_random_warm_up(tmp_path):
    choice = suggested.suggested_walk(QUADRUPED)
    assert choice.task == {"gait": "trot", "gait_stride": 0.3, "action_scale": 0.1}
    assert choice.train == {"random_steps": 0}
    assert choice.built.gait is not None
    walked = float(choice.notes[0].split(" walks at least ")[1].split(" m")[0])
    assert walked > 2  # the fixture's generator alone walks 3.6 m or more in 20 s on each of 3 resets
    assert suggested.suggested_walk(QUADRUPED).notes == choice.notes  # the trial's resets are seeded
    assert len(choice.notes) == 1  # no fragility warning: under the noise it still walks most of the way
    # The written spec loads with exactly that task and warm-up.
    path = tmp_path / "q.yaml"
    path.write_text(suggest(urdf=QUADRUPED, task="walk", relative_to=tmp_path))
    spec = bsn.load_spec(path)
    task = spec.robot.task
    assert (task.gait, task.gait_stride, task.action_scale) == ("trot", 0.3, 0.1)
    assert spec.train.random_steps == 0


def test_a_robot_that_falls_with_the_generator_gets_plain_pd_targets(monkeypatch):
    """A slow trot (4 s cycles, lifting 0.3 of the standing height) tips the fixture over: no gait then,
    and the plain walk's own standing pose and action scale."""
    monkeypatch.setattr(suggested, "RESIDUAL_TROT", {**suggested.RESIDUAL_TROT, "gait_period": 4.0, "gait_lift": 0.3})
    choice = suggested.suggested_walk(QUADRUPED)
    assert choice.task == {} and choice.train == {}
    assert choice.notes[0].startswith("gait: none (with the trot generator at zero action the robot falls after")
    plain = build(QUADRUPED, WalkTask())
    assert choice.built.gait is None and choice.built.default_pose == pytest.approx(plain.default_pose)
    gain, bias = choice.built.model.actuator_gainprm[0, 0], choice.built.model.actuator_biasprm[0, 1]
    assert -gain / bias == pytest.approx(WalkTask().action_scale)  # kp x scale over -kp: walk's 0.25 rad


def test_a_generator_that_cannot_run_says_why_in_one_reason(monkeypatch, tmp_path):
    monkeypatch.setattr(suggested, "RESIDUAL_TROT", {**suggested.RESIDUAL_TROT, "gait_lift": 0.5})
    choice = suggested.suggested_walk(QUADRUPED)
    assert choice.task == {} and "cannot reach" in choice.notes[0] and "default_pose" not in choice.notes[0]
    text = suggest(urdf=QUADRUPED, task="walk", relative_to=tmp_path)
    assert "task: walk}\ntactics:" in text and "train:" not in text


def test_a_model_with_its_own_motors_keeps_them_and_gets_no_gait(tmp_path):
    text = suggest(mjcf=ANT, task="walk", relative_to=tmp_path)
    assert "# walk drives 8 torque motors: the model's own, or bsn's for task.actuation: torque" in text
    assert "# gait: none (the trot generator cannot run here: trot moves the PD servos' set points" in text
    assert "task: walk}\ntactics:" in text and "train:" not in text


def test_the_trial_times_the_robot_up_and_measures_its_travel_from_where_it_started():
    env = gymnasium.make("bsn/Walk-v0", model=str(QUADRUPED), gait="trot", gait_stride=0.3).unwrapped
    env.built.start_qpos[env._base] += 5.0  # starts 5 m along x: the travel, not the place, is measured
    seconds, forward, stood = suggested._trial(env, seed=1)
    assert stood and seconds == pytest.approx(suggested.TRIAL_SECONDS)
    assert 2 < forward < 7 and forward == pytest.approx(_travel(env, seed=1))  # the place would be 8-10 m
    falling = gymnasium.make("bsn/Walk-v0", model=str(QUADRUPED), gait="trot", gait_period=4.0, gait_lift=0.3)
    seconds, _, stood = suggested._trial(falling.unwrapped, seed=0)
    assert not stood and 0 < seconds < suggested.TRIAL_SECONDS


def _travel(env, seed: int) -> float:
    """The base's +x travel over TRIAL_SECONDS at zero action from the reset of `seed`, stepped here."""
    _, info = env.reset(seed=seed)
    start = env.data.qpos[env._base]
    assert start == pytest.approx(info["x_position"])
    for _ in range(round(suggested.TRIAL_SECONDS / env.dt)):
        env.step(env._centre)
    return env.data.qpos[env._base] - start


def test_a_control_step_that_does_not_divide_the_trial_still_counts_a_robot_that_stood(monkeypatch):
    """At a 0.003 s timestep walk's step is 0.051 s: 392.2 steps make 20 s, so the trial runs 393."""
    monkeypatch.setattr(suggested, "RESIDUAL_TROT", {**suggested.RESIDUAL_TROT, "timestep": 0.003})
    env = gymnasium.make("bsn/Walk-v0", model=str(QUADRUPED), **suggested.RESIDUAL_TROT).unwrapped
    assert env.dt == pytest.approx(0.051)
    seconds, _, stood = suggested._trial(env, seed=0)
    assert stood and seconds >= suggested.TRIAL_SECONDS
    assert suggested.suggested_walk(QUADRUPED).task["gait"] == "trot"


def test_a_generator_that_does_not_carry_the_robot_forward_is_not_chosen(monkeypatch):
    """Walk pays +x; a generator that stands or walks backwards (a base turned round) gets plain walk."""
    monkeypatch.setattr(suggested, "_trial", lambda env, seed, noise=0.0: (20.0, 0.4 if seed else -1.25, True))
    choice = suggested.suggested_walk(QUADRUPED)
    assert choice.task == {} and choice.train == {}
    assert choice.notes == ["gait: none (the trot generator alone moves the robot -1.2 m in 20 s)"]


def test_exploration_sized_noise_moves_the_trial_and_a_gait_it_breaks_gets_a_warning(monkeypatch):
    env = gymnasium.make("bsn/Walk-v0", model=str(QUADRUPED), **suggested.RESIDUAL_TROT).unwrapped
    still = suggested._trial(env, seed=0)
    noisy = suggested._trial(env, seed=0, noise=suggested.TRIAL_NOISE)
    assert noisy[2] and noisy[1] != still[1] and noisy == suggested._trial(env, seed=0, noise=suggested.TRIAL_NOISE)
    assert noisy[1] > still[1] / 2  # the fixture's gait bears a young policy's noise (Spot's does not)

    def trial(env, seed, noise=0.0):  # stays up and walks 3 m at zero action; under noise 1 m, or falls
        return (20.0, 3.0, True) if not noise else (20.0, 1.0, True) if seed else (4.5, 0.2, False)

    monkeypatch.setattr(suggested, "_trial", trial)
    choice = suggested.suggested_walk(QUADRUPED)
    assert choice.task["gait"] == "trot"  # a warning, not another choice: plain PD has not done better
    assert choice.notes[1].startswith(
        "warning: a fragile gait: under Gaussian actions of std 0.2 (a young policy's exploration) the robot "
        "falls after 4.5 s in 1 of 3 episodes"
    )
    monkeypatch.setattr(suggested, "_trial", lambda env, seed, noise=0.0: (20.0, 1.0 if noise else 3.0, True))
    assert "moves 1 m on average against 3 m at zero action" in suggested.suggested_walk(QUADRUPED).notes[1]
