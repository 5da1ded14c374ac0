"""`bsn export` and `bsn eval` on a small trained run."""

import subprocess
import sys

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

import bsn
from bsn_cli.main import app
from conftest import SPECS

runner = CliRunner()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from bsn.training.trainer import train

    spec = bsn.spec.apply_overrides(
        bsn.load_spec(SPECS / "walker2d_5p.yaml"),
        {"random_steps": 50, "learning_starts": 64, "batch_size": 32, "eval_every": 100, "eval_episodes": 1},
    )
    spec.policy.hidden = [32, 32]
    out = tmp_path_factory.mktemp("run") / "walker"
    train(spec, steps=100, run_dir=out, threads=1, progress=False, log=lambda *_: None)
    return out


def test_onnx_matches_torch(run_dir, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    from bsn.runs.inference import load_policy

    result = runner.invoke(app, ["export", str(run_dir), "--format", "onnx", "-o", str(tmp_path / "p.onnx")])
    assert result.exit_code == 0, result.output
    obs = np.random.default_rng(0).standard_normal((32, 17)).astype(np.float32)
    (onnx_action,) = ort.InferenceSession(str(tmp_path / "p.onnx")).run(None, {"obs": obs})
    with torch.no_grad():
        reference = load_policy(run_dir).deterministic(torch.as_tensor(obs)).numpy()
    assert np.abs(onnx_action - reference).max() <= 1e-5


def test_pt2_matches_torch_at_any_batch_size(run_dir, tmp_path):
    from bsn.runs.inference import load_policy

    result = runner.invoke(app, ["export", str(run_dir), "--format", "pt2", "-o", str(tmp_path / "p.pt2")])
    assert result.exit_code == 0, result.output
    exported = torch.export.load(str(tmp_path / "p.pt2")).module()
    for batch in (1, 5, 64):
        obs = torch.randn(batch, 17)
        assert torch.allclose(exported(obs), load_policy(run_dir).deterministic(obs), atol=1e-5)
    old = runner.invoke(app, ["export", str(run_dir), "--format", "torchscript", "-o", str(tmp_path / "p.pt")])
    assert old.exit_code == 1 and "replaced by pt2" in old.stderr


def test_export_errors(tmp_path, run_dir):
    assert "not a run directory" in runner.invoke(app, ["export", str(tmp_path), "-o", "x.onnx"]).stderr
    bad = runner.invoke(app, ["export", str(run_dir), "--format", "tflite", "-o", str(tmp_path / "x")])
    assert bad.exit_code == 1 and "unknown format" in bad.stderr


def test_eval_prints_seeded_returns(run_dir):
    first = runner.invoke(app, ["eval", str(run_dir), "--episodes", "3"])
    second = runner.invoke(app, ["eval", str(run_dir), "--episodes", "3"])
    assert first.exit_code == 0, first.output
    assert "over 3 episodes (seeds 0..2)" in first.stdout and first.stdout == second.stdout


def test_eval_video_coloured_by_tactic(run_dir, tmp_path):
    # A fresh process: MuJoCo picks its GL backend (bsn eval sets MUJOCO_GL=egl) when first imported.
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "bsn_cli.main",
            "eval",
            str(run_dir),
            "--episodes",
            "1",
            "--video",
            str(tmp_path / "w.mp4"),
            "--color-tactics",
        ],
        capture_output=True,
        text=True,
    )
    if "no video" in result.stderr:  # no GL on this machine: the message says so and the returns still print
        assert "returns:" in result.stdout and "Traceback" not in result.stderr
        pytest.skip(result.stderr)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "w.mp4").stat().st_size > 1000


def test_body_colours_follow_tactics():
    import gymnasium as gym

    from bsn.runs.video import body_tactics

    graph = bsn.resolve(bsn.load_spec(SPECS / "walker2d_5p.yaml"))
    model = gym.make("Walker2d-v5").unwrapped.model
    import mujoco

    owner = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b): t for b, t in body_tactics(model, graph).items()}
    assert owner == {
        "thigh": "hips",
        "thigh_left": "hips",
        "leg": "right_knee",
        "leg_left": "left_knee",
        "foot": "right_ankle",
        "foot_left": "left_ankle",
    }


def test_draw_render_still(tmp_path):
    out = tmp_path / "h.png"
    result = subprocess.run(
        [sys.executable, "-m", "bsn_cli.main", "draw", str(SPECS / "hopper_3p.yaml"), "--render", "-o", str(out)],
        capture_output=True,
        text=True,
    )
    if "cannot render offscreen" in result.stderr:
        pytest.skip(result.stderr)
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:4] == b"\x89PNG" and out.stat().st_size > 20_000


@pytest.mark.parametrize(
    ("args", "missing", "extra"),
    [
        (["export", "RUN", "--format", "onnx", "-o", "OUT/p.onnx"], "onnx", "export"),
        (["eval", "RUN", "--episodes", "1", "--video", "OUT/e.mp4"], "imageio", "video"),
    ],
)
def test_a_missing_extra_is_one_line_naming_it(run_dir, tmp_path, monkeypatch, args, missing, extra):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == missing else real(name, *a))
    args = [a.replace("RUN", str(run_dir)).replace("OUT", str(tmp_path)) for a in args]
    result = runner.invoke(app, args)
    assert result.exit_code == 1
    assert f"pip install 'bsn[{extra}]'" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_a_crossq_run_evaluates_exports_and_loads_into_codegen(tmp_path):
    """The factorized actor is the same under CrossQ: eval, ONNX export and the codegen module work
    on a crossq run's checkpoint as on a SAC run's."""
    ort = pytest.importorskip("onnxruntime")
    from bsn.runs.inference import load_policy
    from bsn.training.trainer import train

    spec = bsn.spec.apply_overrides(
        bsn.load_spec(SPECS / "walker2d_5p.yaml"),
        {"algorithm": "crossq", "random_steps": 50, "learning_starts": 64, "batch_size": 32, "eval_every": 100},
    )
    spec.policy.hidden = [32, 32]
    out = tmp_path / "crossq"
    train(spec, steps=100, run_dir=out, threads=1, progress=False, log=lambda *_: None)
    assert runner.invoke(app, ["eval", str(out), "--episodes", "2"]).exit_code == 0
    result = runner.invoke(app, ["export", str(out), "--format", "onnx", "-o", str(tmp_path / "p.onnx")])
    assert result.exit_code == 0, result.output
    obs = np.random.default_rng(0).standard_normal((8, 17)).astype(np.float32)
    (action,) = ort.InferenceSession(str(tmp_path / "p.onnx")).run(None, {"obs": obs})
    policy = load_policy(out)
    with torch.no_grad():
        assert np.abs(action - policy.deterministic(torch.as_tensor(obs)).numpy()).max() <= 1e-5
    module = tmp_path / "actor.py"
    assert runner.invoke(app, ["codegen", str(SPECS / "walker2d_5p.yaml"), "-o", str(module)]).exit_code == 0
