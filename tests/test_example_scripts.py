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


def test_seed_table_reads_the_last_evaluation_its_distances_and_the_late_evaluations_under_a_threshold(tmp_path):
    seed_table = _script("seed_table")
    evaluations = tmp_path / "walk_evaluations.csv"
    evaluations.write_text(
        "algo,seed,step,mean_return,std_return,returns,commit\n"
        "a,0,10000,1200,0,1200,x\na,0,20000,700,0,700,x\na,0,40000,1500,0,1500,x\na,0,30000,900,0,900,x\n"
        "b,1,10000,300,0,300,x\n"
    )
    (tmp_path / "walk_forward.csv").write_text(
        "algo,seed,step,mean_forward,forward,commit\n"
        "a,0,40000,2,1.0 3.0,x\nb,1,10000,-1,-1.0,x\n"
    )
    a, b = seed_table.seed_table(evaluations, from_step=20000, below=1000)
    # the rows are sorted by step: the last is 40k (1,500), not the CSV's last row (30k)
    assert (a["step"], a["return"], a["forward"], a["worst_forward"]) == (40000, 1500.0, 2.0, 1.0)
    assert a["lowest_late"] == (20000, 700.0) and a["under"] == [20000, 30000] and a["late"] == 3
    assert (b["return"], b["forward"], b["lowest_late"], b["under"]) == (300.0, -1.0, None, [])
