"""`bsn codegen`: the generated standalone actor equals the library actor, and is ruff-clean."""

import importlib.util
import subprocess

import pytest
import torch

import bsn
from bsn.policy.actor import build_actor
from bsn.runs.codegen import generate, ruff_binary
from conftest import SPECS

OBS_DIM = {"Hopper-v5": 11, "Walker2d-v5": 17, "Humanoid-v5": 348}


def load_module(path):
    module_spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    return module


def generated_pair(spec, tmp_path):
    graph = bsn.resolve(spec)
    obs_dim = OBS_DIM[spec.robot.env]
    path = tmp_path / f"{spec.name}_actor.py"
    path.write_text(generate(spec, graph, obs_dim))
    module = load_module(path)
    cls = next(v for k, v in vars(module).items() if k.endswith("Actor") and isinstance(v, type))
    torch.manual_seed(0)
    library = build_actor(graph, obs_dim, spec.policy)
    standalone = cls()
    standalone.load_state_dict(library.state_dict())  # strict: the keys match exactly
    return path, library, standalone, obs_dim


@pytest.mark.parametrize("spec_name", sorted(p.stem for p in SPECS.glob("*.yaml")))
@pytest.mark.parametrize(("trunk", "std"), [("separate", "log_std"), ("shared", "log_std"), ("separate", "clamped")])
def test_generated_actor_equals_the_library_actor(spec_name, trunk, std, tmp_path):
    spec = bsn.load_spec(SPECS / f"{spec_name}.yaml")
    spec.policy.trunk, spec.policy.std = trunk, std
    path, library, standalone, obs_dim = generated_pair(spec, tmp_path)
    assert "import torch" in path.read_text() and "bsn" not in path.read_text().split('"""', 2)[2].split("class")[0]
    obs = torch.randn(16, obs_dim)
    noise = torch.randn(16, library.action_dim)
    with torch.no_grad():
        lib = library(obs, noise=noise)
        action, log_prob = standalone.sample(obs, noise)
        assert (library.to_env(lib.action) - action).abs().max() <= 1e-6
        assert (lib.log_prob - log_prob).abs().max() <= 1e-6 * max(1.0, lib.log_prob.abs().max().item())
        assert (library.to_env(library.act(obs)) - standalone.act(obs)).abs().max() <= 1e-6


@pytest.mark.skipif(ruff_binary() is None, reason="ruff not installed")
def test_generated_code_is_ruff_clean(tmp_path):
    ruff = ruff_binary()
    path, *_ = generated_pair(bsn.load_spec(SPECS / "humanoid_9p.yaml"), tmp_path)
    text = path.read_text()
    assert "# right_knee: right_knee (actions [6]); sees right_hip (actions [3, 4, 5])" in text
    lint = subprocess.run(
        [ruff, "check", "--isolated", "--select", "E,F,W,I,B,UP", "--line-length", "120", str(path)],
        capture_output=True,
        text=True,
    )
    assert lint.returncode == 0, lint.stdout
    fmt = subprocess.run(
        [ruff, "format", "--isolated", "--check", "--line-length", "120", str(path)], capture_output=True, text=True
    )
    assert fmt.returncode == 0, fmt.stdout


def test_generated_actor_loads_a_checkpoint(tmp_path):
    from bsn.training.trainer import train

    spec = bsn.spec.apply_overrides(
        bsn.load_spec(SPECS / "hopper_3p.yaml"),
        {"random_steps": 50, "learning_starts": 64, "batch_size": 32, "eval_every": 100, "eval_episodes": 1},
    )
    run = train(spec, steps=100, run_dir=tmp_path / "run", threads=1, progress=False, log=lambda *_: None)
    path, library, standalone, _ = generated_pair(spec, tmp_path)
    ckpt = sorted((run.run_dir / "checkpoints").glob("*.pt"))[-1]
    standalone.load_bsn_checkpoint(str(ckpt))
    from bsn.runs.inference import load_policy

    trained = load_policy(run.run_dir)
    obs = torch.randn(4, 11)
    assert torch.allclose(standalone.act(obs), trained.deterministic(obs), atol=1e-6)
