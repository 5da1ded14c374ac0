"""The report: comparison statistics against a reference algorithm."""

import numpy as np
import pytest
from typer.testing import CliRunner

from bsn.study.report import Curves, comparison_table, report, table
from bsn.study.results import ResultsDB
from bsn.study.stats import compare, probability_of_improvement
from bsn_cli.main import app

# -- statistics, against values worked out by hand ------------------------------------------


def test_probability_of_improvement_counts_ties_as_half():
    assert probability_of_improvement([1, 2, 3], [2, 2, 2]) == pytest.approx((0 + 0.5 + 1) / 3)
    assert probability_of_improvement([3, 4], [1, 2]) == 1.0
    assert probability_of_improvement([1, 2], [3, 4]) == 0.0
    assert probability_of_improvement([1], [1]) == 0.5
    assert probability_of_improvement([1, 5], [2, 3, 4]) == pytest.approx(3 / 6)  # 5 beats all three, 1 none


def test_comparison_bootstraps_the_seeds_of_each_algorithm_independently():
    # x's resampled mean is 0, 5 or 10 with probabilities 1/4, 1/2, 1/4; y has one seed. Both ends
    # hold far more than 2.5% of the resamples, so the 95% intervals reach them exactly.
    c = compare([0.0, 10.0], [0.0])
    assert c.difference == 5.0 and c.difference_ci == (0.0, 10.0)
    # P(X > 0) of a resample: 1/2 (both seeds 0: ties), 3/4 or 1.
    assert c.improvement == 0.75 and c.improvement_ci == (0.5, 1.0)
    flipped = compare([0.0], [0.0, 10.0])  # the reference's seeds are resampled too
    assert flipped.difference == -5.0 and flipped.difference_ci == (-10.0, 0.0)
    assert flipped.improvement == 0.25 and flipped.improvement_ci == (0.0, 0.5)
    same = compare([5.0, 5.0, 5.0], [2.0, 2.0])
    assert same.difference_ci == (3.0, 3.0) and same.improvement_ci == (1.0, 1.0)
    assert compare([1.0, 4.0, 2.0], [3.0, 0.0]) == compare([1.0, 4.0, 2.0], [3.0, 0.0])  # fixed RNG seed


def _curves():
    steps = np.array([90_000, 100_000])  # both in the last 20% of 100k
    sac = np.array([[100.0, 100.0], [210.0, 210.0]])  # [seeds, steps]
    bsac = np.array([[150.0, 250.0], [130.0, 150.0]])
    return Curves("E", {"sac": steps, "bsac": steps}, {"sac": sac, "bsac": bsac})


def test_comparison_table_at_the_final_step_and_over_the_last_20_percent():
    text = comparison_table(_curves())
    lines = text.splitlines()
    assert lines[0].startswith("| E against sac (2 seeds) | seeds | 100,000 steps: mean - sac [95% CI] |")
    assert "average of (80,000, 100,000]: P(better than sac) [95% CI]" in lines[0]
    # Final: bsac [250, 150] against sac [100, 210]: 200 - 155 = +45; 3 of 4 pairs better. The CI of
    # the difference runs from both bsac seeds at 150 against both sac seeds at 210 (-60) to 250
    # against 100 (+150); each end has probability 1/16 > 2.5%.
    # Last 20%: bsac [200, 140] against [100, 210]: +15, 2 of 4 pairs, CI -70 .. +100.
    assert lines[2] == "| bsac | 2 | +45 [-60, +150] | 0.75 [0.00, 1.00] | +15 [-70, +100] | 0.50 [0.00, 1.00] |"
    assert len([line for line in lines if line.startswith("| sac")]) == 0  # no row for the reference itself
    assert comparison_table(_curves(), reference="sb3-sac") == ""  # no such algorithm: no table
    bsac_as_reference = comparison_table(_curves(), reference="bsac").splitlines()[2]
    assert bsac_as_reference.startswith("| sac | 2 | -45 [-150, +60] | 0.25 [0.00, 1.00] |")
    assert report(_curves()) == table(_curves()) + "\n" + text


def test_cli_plot_writes_the_comparison_and_says_when_the_reference_is_missing(tmp_path):
    db = ResultsDB(tmp_path / "results.db")
    for algo, base in (("sac", 100.0), ("bsac", 50.0)):
        for seed in range(2):
            rid = db.upsert_run(
                f"E/{algo}/{seed}", env="E", algo=algo, seed=seed, steps=20, config={}, versions={}, status="finished"
            )
            for step in (10, 20):
                db.add_eval(rid, step, [base + seed + step])
    runner = CliRunner()
    drawn = runner.invoke(app, ["plot", "--workspace", str(tmp_path)])
    assert drawn.exit_code == 0, drawn.output
    assert "| bsac | 2 | -50 [-51, -49] | 0.00 [0.00, 0.00] |" in (tmp_path / "plots" / "E.md").read_text()
    other = runner.invoke(app, ["plot", "--workspace", str(tmp_path), "--reference", "x"])
    assert other.exit_code == 0 and "no algorithm labelled 'x'" in other.stderr
    assert "against" not in (tmp_path / "plots" / "E.md").read_text()
