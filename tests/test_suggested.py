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
    walked = float(choice.notes[0].split(" walks ")[1].split(" m")[0])
    assert walked > 2  # the fixture's generator alone walks about 5 m in 20 s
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
    assert "# gait: none (the trot generator cannot run here: trot moves the PD servos' set points" in text
    assert "task: walk}\ntactics:" in text and "train:" not in text


def test_the_trial_counts_the_steps_until_the_robot_falls():
    env = gymnasium.make("bsn/Walk-v0", model=str(QUADRUPED), gait="trot", gait_stride=0.3).unwrapped
    steps, forward = suggested._trial(env)
    assert steps == round(suggested.TRIAL_SECONDS / env.dt) and forward > 0
    falling = gymnasium.make("bsn/Walk-v0", model=str(QUADRUPED), gait="trot", gait_period=4.0, gait_lift=0.3)
    steps, _ = suggested._trial(falling.unwrapped)
    assert 0 < steps < round(suggested.TRIAL_SECONDS / env.dt)
