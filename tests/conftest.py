from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"
FIXTURES = Path(__file__).resolve().parent / "fixtures"

# hopper_3p with tiny networks: fast enough for many short training runs; tests add a train: block.
TINY_HOPPER = """
name: tiny_hopper
robot: {env: Hopper-v5}
policy: {hidden: [32, 32]}
tactics:
  - {name: hip, actuators: [thigh_joint]}
  - {name: knee, actuators: [leg_joint], parents: [hip]}
  - {name: ankle, actuators: [foot_joint], parents: [knee]}
"""

# TINY_HOPPER with a toy trainer: a few hundred steps train in seconds, evaluating every 100.
TINY_HOPPER_TRAINING = (
    TINY_HOPPER
    + """train:
  random_steps: 100
  learning_starts: 100
  batch_size: 32
  critic_hidden: [32, 32]
  eval_every: 100
  eval_episodes: 2
  log_every: 50
  checkpoint_every: 150
"""
)


@pytest.fixture
def write_spec(tmp_path):
    """Write dedented YAML to a file and return its path."""

    def write(text: str, name: str = "spec.yaml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text).lstrip("\n"))
        return path

    return write


def broken_toolchain(device="cpu"):
    """Stands in for bsn.training.update.compiled on a machine without a C++ compiler: the compiled
    update raises what torch.compile raises there, at its first call."""
    from torch._dynamo.exc import BackendCompilerFailed
    from torch._inductor.exc import InvalidCxxCompiler

    def inductor(*args):
        pass

    def fail(*args):
        raise BackendCompilerFailed(inductor, InvalidCxxCompiler(), None)

    return fail
