"""The example scripts' arithmetic (examples/new_robot/public), on small made-up run directories."""

from __future__ import annotations

import importlib.util
import math

from conftest import ROOT


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / "new_robot" / "public" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_critic_health_windows_the_loss_q_and_evaluations_by_training_step(tmp_path):
    critic_health = _script("critic_health")
    rows = ["step,losses/critic,charts/q_mean"]
    # (0k, 2k]: losses 1, 3 (median 2); (2k, 4k]: 10, nan (a row before the first update), 30.
    rows += ["1000,1,100", "2000,3,90", "3000,10,50", "3500,,", "4000,30,40"]
    (tmp_path / "metrics.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "evaluations.csv").write_text("step,mean_return\n2000,500\n4000,100\n4000,300\n")
    got = critic_health.windows(tmp_path, 2000)
    assert got == [(0, 2000, 2.0, 3.0, 95.0, 500.0), (2000, 4000, 20.0, 30.0, 45.0, 200.0)]
    (tmp_path / "evaluations.csv").write_text("step,mean_return\n")
    assert all(math.isnan(row[-1]) for row in critic_health.windows(tmp_path, 2000))
