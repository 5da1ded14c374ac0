"""The report: comparison statistics, the evaluations CSV and its round trip, per-tactic diagnostics."""

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from bsn.storage.run_dir import CsvLog, RunDir
from bsn.study import evaluations
from bsn.study.diagnostics import by_env, plot_tactics, tactic_curves
from bsn.study.report import Curves, comparison_table, load_csv, load_curves, report, table
from bsn.study.results import ResultsDB
from bsn.study.stats import compare, probability_of_improvement
from bsn.training.update import metric_names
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


def test_a_comparison_of_named_rows_is_at_their_final_step_not_a_stopped_probes():
    curves = _curves()
    curves.steps["probe"], curves.returns["probe"] = curves.steps["sac"][:1], curves.returns["sac"][:, :1]
    named = comparison_table(curves, "sac", ["bsac"]).splitlines()
    assert named[0].startswith("| E against sac (2 seeds) | seeds | 100,000 steps: mean - sac [95% CI] |")
    assert named[2] == comparison_table(_curves()).splitlines()[2]  # as if the probe were not there
    assert "100,000 steps" not in comparison_table(curves).splitlines()[0]  # every row: the probe's last step


def test_several_references_each_with_the_rows_it_names():
    curves = _curves()
    curves.steps["bsac-paper"], curves.returns["bsac-paper"] = curves.steps["sac"], curves.returns["sac"] + 1
    both = report(curves, ["sac=bsac", "bsac-paper=sac"])
    against_sac, against_paper = both.split("| E against ")[1:]
    assert against_sac.startswith("sac (2 seeds)") and "\n| bsac | 2 |" in against_sac
    assert "| bsac-paper |" not in against_sac
    assert against_paper.startswith("bsac-paper (2 seeds)") and "\n| sac | 2 | -1 [-111, +109] | 0.25 " in against_paper
    assert "| bsac |" not in against_paper
    assert report(curves, "sac").count("| E against ") == 1 and "| bsac-paper | 2 | +1 [" in report(curves)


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


# -- the evaluations CSV --------------------------------------------------------------------


def _store(path, runs, commit="abc1234"):
    """A results store with runs {(algo, seed, budget): {step: [returns]}}."""
    db = ResultsDB(path)
    for (algo, seed, budget), evals in runs.items():
        rid = db.upsert_run(
            f"E/{algo}/seed{seed}/{budget}",
            env="E",
            algo=algo,
            seed=seed,
            steps=budget,
            config={},
            versions={"python": "3.11", "commit": commit},
            status="finished",
        )
        for step, returns in evals.items():
            db.add_eval(rid, step, returns)
    return db


def _study(seeds=(0, 1, 2), budget=100_000, algos=("sac", "bsac", "sb3-td3")):
    rng = np.random.default_rng(1)
    return {
        (algo, seed, budget): {
            step: list(rng.normal(step / 100 + 10 * k, 50, size=3)) for step in range(20_000, budget + 1, 20_000)
        }
        for k, algo in enumerate(algos)
        for seed in seeds
    }


def test_csv_round_trip_gives_the_tables_results_db_gives(tmp_path):
    db = _store(tmp_path / "results.db", _study())
    done = evaluations.export(db, tmp_path / "docs", "E")
    assert done.path == tmp_path / "docs" / "E_evaluations.csv"
    assert (done.rows, done.added, done.changed, done.kept) == (45, 45, 0, 0)  # 3 algos x 3 seeds x 5
    lines = done.path.read_text().splitlines()
    assert lines[0] == "algo,seed,step,mean_return,std_return,returns,commit"
    assert lines[1].startswith("bsac,0,20000,") and lines[1].endswith(",abc1234")
    assert len(lines[1].split(",")[5].split()) == 3  # every episode's return
    from_db, from_csv = load_curves(db, "E"), load_csv(done.path)
    assert from_csv.env == "E"
    assert table(from_csv) == table(from_db) and report(from_csv) == report(from_db)
    assert "| bsac | 3 |" in comparison_table(from_csv)
    again = evaluations.export(db, tmp_path / "docs", "E")
    assert (again.added, again.changed, again.kept) == (0, 0, 0) and done.path.read_text() == "\n".join(lines) + "\n"


def test_a_later_export_keeps_the_rows_of_runs_no_longer_in_the_workspace(tmp_path):
    first = _store(tmp_path / "a.db", _study(seeds=(0, 1)), commit="aaaaaaa")
    evaluations.export(first, tmp_path, "E")
    # A new workspace: seed 2 only, and seed 1 of sac again with one evaluation that differs.
    later_runs = _study(seeds=(2,))
    later_runs[("sac", 1, 100_000)] = {40_000: [1.0, 2.0, 3.0]}
    later = _store(tmp_path / "b.db", later_runs, commit="bbbbbbb")
    done = evaluations.export(later, tmp_path, "E")
    # 30 old rows; sac seed 1 is replaced as a whole: its 40k row changed, its other 4 rows dropped
    # (never one run's rows mixed with another's).
    assert (done.added, done.changed, done.kept, done.dropped) == (15, 1, 25, 4)
    rows = {r.key: r for r in evaluations.read(done.path)}
    assert len(rows) == done.rows == 41
    assert rows[("sac", 1, 40_000)].mean == 2.0 and rows[("sac", 1, 40_000)].commit == "bbbbbbb"
    assert ("sac", 1, 60_000) not in rows and [k for k in rows if k[:2] == ("sac", 1)] == [("sac", 1, 40_000)]
    assert rows[("sac", 0, 60_000)].commit == "aaaaaaa" and rows[("bsac", 2, 20_000)].commit == "bbbbbbb"
    assert load_csv(done.path).returns["sac"].shape == (3, 1)  # the steps all three sac seeds have: 40k


def test_one_seed_run_at_two_budgets_is_one_seed(tmp_path):
    runs = {
        ("sac", 0, 20_000): {10_000: [1.0], 20_000: [2.0]},
        ("sac", 0, 30_000): {10_000: [5.0], 20_000: [6.0], 30_000: [7.0]},
    }
    curves = load_curves(_store(tmp_path / "r.db", runs), "E")
    assert curves.returns["sac"].tolist() == [[5.0, 6.0, 7.0]]  # the longer run gives the rows


def test_runs_recorded_before_commits_were_say_unknown(tmp_path):
    db = ResultsDB(tmp_path / "r.db")
    rid = db.upsert_run("E/a/seed0/10", env="E", algo="a", seed=0, steps=10, config={}, versions={}, status="finished")
    db.add_eval(rid, 10, [1.0])
    assert [r.commit for r in evaluations.from_db(db, "E")] == ["unknown"]


def test_a_csv_without_the_columns_is_refused(tmp_path):
    path = tmp_path / "E_evaluations.csv"
    path.write_text("step,mean_return\n1,2\n")
    with pytest.raises(evaluations.EvaluationsError, match="no column algo, seed"):
        evaluations.read(path)


HEADER = "algo,seed,step,mean_return,std_return,returns,commit\n"


@pytest.mark.parametrize(
    "rows, message",
    [
        (
            "a,0,10,1.0,0.0,1.000,c\na,0,10,2.0,0.0,2.000,c\n",
            "line 3: a second row for a 0 10 (the first is on line 2)",
        ),
        ("a,0,10,1.0,0.0,1.000,c\na,0,10,1.0,0.0,1.000,c\n", "line 3: a second row for a 0 10"),
        ("a,0,10,nan,0.0,1.000,c\n", "line 2: mean_return, std_return and returns must be finite numbers"),
        ("a,0,10,1.0,0.0,inf 1.000,c\n", "line 2: mean_return, std_return and returns must be finite"),
    ],
)
def test_conflicting_or_non_finite_rows_are_refused_and_export_writes_nothing(tmp_path, rows, message):
    path = tmp_path / "E_evaluations.csv"
    path.write_text(HEADER + rows)
    with pytest.raises(evaluations.EvaluationsError, match=message.replace("(", r"\(").replace(")", r"\)")):
        evaluations.read(path)
    fresh = [evaluations.Evaluation("a", 0, 10, 5.0, 0.0, (5.0,), "c")]
    with pytest.raises(evaluations.EvaluationsError):
        evaluations.export(fresh, tmp_path, "E")
    assert path.read_text() == HEADER + rows  # nothing written


def test_a_header_only_csv_is_an_error_not_an_empty_report(tmp_path):
    path = tmp_path / "E_evaluations.csv"
    path.write_text(HEADER)
    with pytest.raises(evaluations.EvaluationsError, match="no evaluations in it"):
        load_csv(path)
    result = CliRunner().invoke(app, ["plot", "--csv", str(path)])
    assert result.exit_code == 1 and "no evaluations in it" in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["E_evaluations.csv"]  # no figure half-written


def test_cli_export_then_plot_from_the_csv_alone(tmp_path):
    ws = tmp_path / "ws"
    _store(ws / "results.db", _study())
    runner = CliRunner()
    exported = runner.invoke(app, ["results", "export", "--workspace", str(ws), "--out", str(tmp_path / "docs")])
    assert exported.exit_code == 0, exported.output
    assert "E_evaluations.csv: 45 rows (45 new, 0 changed, 0 kept from the file)" in exported.stdout
    from_db = runner.invoke(app, ["plot", "--workspace", str(ws)])
    assert from_db.exit_code == 0, from_db.output
    from_csv = runner.invoke(app, ["plot", "--from", str(tmp_path / "docs"), "--workspace", str(tmp_path / "none")])
    assert from_csv.exit_code == 0, from_csv.output
    docs = tmp_path / "docs"
    assert (docs / "E.md").read_text() == (ws / "plots" / "E.md").read_text()
    assert "| E against sac (3 seeds) |" in (docs / "E.md").read_text()
    # What ran, from E_runs.csv beside the evaluations: the same table results.db gives.
    assert "| bsac | 100,000 | 0 1 2 | - | 0.0 | unknown | abc1234 |" in (docs / "E.md").read_text()
    for name in ("E.png", "E.svg", "E_seeds.png"):
        assert (docs / name).stat().st_size > 5000
    # the same data redraws to the same SVG (no date, fixed ids): a redraw is no change in git
    assert (docs / "E.svg").read_bytes() == (ws / "plots" / "E.svg").read_bytes()
    other = runner.invoke(
        app, ["plot", "--csv", str(docs / "E_evaluations.csv"), "--out-dir", str(tmp_path / "o"), "--reference", "x"]
    )
    assert other.exit_code == 0 and "no algorithm labelled 'x'" in other.stderr
    assert "against" not in (tmp_path / "o" / "E.md").read_text()
    empty = runner.invoke(app, ["plot", "--from", str(tmp_path / "o")])
    assert empty.exit_code == 1 and "no *_evaluations.csv" in empty.stderr
    assert not list(docs.glob("E_vs_*"))  # a bare reference draws no group figure


def test_a_reference_that_names_its_rows_gets_its_own_figure(tmp_path):
    from bsn.study.report import draw

    db = _store(tmp_path / "results.db", _study())
    written, _ = draw(load_curves(db, "E"), tmp_path / "o", ["sac=bsac,nope", "sb3-td3"])
    names = sorted(p.name for p in written)
    assert "E_vs_sac.png" in names and "E_vs_sac.svg" in names and not [n for n in names if "sb3-td3" in n]
    svg = (tmp_path / "o" / "E_vs_sac.svg").read_text()
    assert "bsac (n=3)" in svg and "sac (n=3)" in svg and "sb3-td3" not in svg  # only the group's curves


# -- per-tactic diagnostics -----------------------------------------------------------------


def _bsn_run(path, seed, tactics=("hip", "knee")):
    """A run directory with the trainer's metric columns: empty before updates start, as it writes them."""
    files = RunDir(path)
    path.mkdir(parents=True)
    files.write_config(
        {"spec": {"name": "tiny", "robot": {"env": "Hopper-v5"}, "train": {"eval_every": 500}}, "seed": seed}
    )
    log = CsvLog(files.metrics_file)
    fields = ["step", "episodes", "updates", "charts/episode_return", *metric_names(list(tactics), False)]
    log.write({"step": 250, "episodes": 3, "updates": 0}, fields)
    for step in (500, 750, 1000):
        values = {f"tactic/{t}/entropy": step / 1000 + i for i, t in enumerate(tactics)}
        values |= {f"tactic/{t}/alpha": 1000 / step for t in tactics}
        log.write({"step": step, "episodes": 5, "updates": step - 250, **values})
    return path


def test_tactic_curves_read_each_tactic_from_metrics_csv(tmp_path):
    curves = tactic_curves(_bsn_run(tmp_path / "run", seed=3))
    assert curves.label == "tiny seed 3" and list(curves.entropy) == ["hip", "knee"]
    assert curves.steps.tolist() == [250, 500, 750, 1000]
    assert math.isnan(curves.entropy["hip"][0]) and curves.entropy["knee"][1:].tolist() == [1.5, 1.75, 2.0]
    assert curves.alpha["hip"][1:].tolist() == [2.0, 1000 / 750, 1.0]
    (tmp_path / "sb3").mkdir()
    assert tactic_curves(tmp_path / "sb3") is None  # an SB3 run has no metrics.csv
    written = plot_tactics([curves, curves], tmp_path / "t.png", "Hopper-v5")
    assert written.stat().st_size > 5000
    twins = by_env([tmp_path / "run", _bsn_run(tmp_path / "again", seed=3), _bsn_run(tmp_path / "other", seed=4)])
    assert [c.label for c in twins["Hopper-v5"]] == ["tiny seed 3 (run)", "tiny seed 3 (again)", "tiny seed 4"]


def test_tactic_metrics_are_averaged_on_the_evaluation_grid_and_over_seeds(tmp_path):
    from bsn.study import diagnostics

    curves = tactic_curves(_bsn_run(tmp_path / "run", seed=0))
    # metrics at 250 (no updates yet), 500, 750, 1000; intervals (0, 500] and (500, 1000]
    rows = diagnostics.on_grid("bsac", 0, curves, every=500)
    assert [(r.step, r.tactic) for r in rows] == [(500, "hip"), (500, "knee"), (1000, "hip"), (1000, "knee")]
    assert [r.entropy for r in rows] == pytest.approx([0.5, 1.5, 0.875, 1.875])
    assert [r.alpha for r in rows] == pytest.approx([2.0, 2.0, (1000 / 750 + 1) / 2, (1000 / 750 + 1) / 2])
    coarse = diagnostics.on_grid("bsac", 0, curves, every=1000)
    assert [r.step for r in coarse] == [1000, 1000]
    assert [r.entropy for r in coarse] == pytest.approx([(0.5 + 0.75 + 1.0) / 3, (1.5 + 1.75 + 2.0) / 3])

    # over seeds: entropies averaged, temperatures by their geometric mean; a step one seed lacks
    # is the other seed's value
    Row = diagnostics.TacticRow
    table = [Row("b", 0, 500, "hip", -1.0, 1.0), Row("b", 1, 500, "hip", -3.0, 4.0), Row("b", 1, 1000, "hip", 2.0, 0.5)]
    (mean,) = diagnostics.by_algorithm(table)
    assert mean.label == "b (2 seeds, mean)" and mean.steps.tolist() == [500, 1000]
    assert mean.entropy["hip"].tolist() == pytest.approx([-2.0, 2.0])
    assert mean.alpha["hip"].tolist() == pytest.approx([2.0, 0.5])


def test_the_last_interval_ends_at_the_final_step_and_intervals_are_means():
    from bsn.study import diagnostics

    nan = math.nan
    curves = diagnostics.TacticCurves(
        "x",
        np.array([1000, 2000, 3000, 4000, 5000]),
        {"hip": np.array([nan, 1.0, 2.0, 9.0, 4.0]), "knee": np.array([nan, 0.5, 0.5, 0.5, -1.0])},
        {"hip": np.array([nan, 1.0, 1.0, 4.0, 2.0]), "knee": np.array([nan, 1.0, 1.0, 1.0, 1.0])},
    )
    # a run of 5,000 steps evaluated every 4,000: at 4,000 and at its last step, 5,000 (not 8,000)
    rows = diagnostics.on_grid("b", 0, curves, every=4000, last_step=5000)
    assert [(r.step, r.tactic) for r in rows] == [(4000, "hip"), (4000, "knee"), (5000, "hip"), (5000, "knee")]
    assert [r.entropy for r in rows] == pytest.approx([4.0, 0.5, 4.0, -1.0])  # means, not medians
    assert [r.alpha for r in rows] == pytest.approx([2.0, 1.0, 2.0, 1.0])
    assert diagnostics.joint_entropy(curves)[1:].tolist() == pytest.approx([1.5, 2.5, 9.5, 3.0])


def test_tactics_csv_round_trip_replaces_a_run_as_a_whole(tmp_path):
    from bsn.study import diagnostics

    Row = diagnostics.TacticRow
    first = [
        Row("bsac", 0, 500, "hip", 0.25, 0.5),
        Row("bsac", 0, 1000, "hip", 0.5, 0.25),
        Row("sac", 0, 500, "body", -1.0, 0.1),
    ]
    path, count = diagnostics.export(first, tmp_path, "E")
    assert (
        path == tmp_path / "E_tactics.csv"
        and count == 3
        and diagnostics.read(path) == sorted(first, key=lambda r: r.key)
    )
    # bsac seed 0 again, with only its first interval: its old 1000 row goes, sac's row stays
    _, count = diagnostics.export([Row("bsac", 0, 500, "hip", 0.75, 0.5)], tmp_path, "E")
    assert count == 2 and diagnostics.read(path) == [Row("bsac", 0, 500, "hip", 0.75, 0.5), first[2]]
    path.write_text("algo,seed,step\nbsac,0,500\n")
    with pytest.raises(evaluations.EvaluationsError, match="not a tactics CSV"):
        diagnostics.read(path)


def test_cli_diagnostics_of_run_dirs_and_of_a_workspace(tmp_path):
    runner = CliRunner()
    runs = [_bsn_run(tmp_path / f"seed{s}", seed=s) for s in (0, 1)]
    drawn = runner.invoke(app, ["plot", "--diagnostics", *map(str, runs), "--out-dir", str(tmp_path / "d")])
    assert drawn.exit_code == 0, drawn.output
    assert (tmp_path / "d" / "Hopper-v5_tactics.png").stat().st_size > 5000
    (tmp_path / "sb3").mkdir()
    refused = runner.invoke(app, ["plot", "--diagnostics", str(tmp_path / "sb3")])
    assert refused.exit_code == 1 and "no per-tactic metrics" in refused.stderr
    assert runner.invoke(app, ["plot", str(runs[0])]).exit_code == 1  # run dirs without --diagnostics

    db = ResultsDB(tmp_path / "ws" / "results.db")
    for seed, run_dir in enumerate(runs):
        _record_run(db, seed, 1000, str(run_dir))
    ws = runner.invoke(app, ["plot", "--workspace", str(tmp_path / "ws"), "--diagnostics"])
    assert ws.exit_code == 0, ws.output
    assert (tmp_path / "ws" / "plots" / "Hopper-v5_tactics.png").stat().st_size > 5000


def test_cli_export_keeps_the_tactic_metrics_in_git_and_plot_from_draws_them(tmp_path, monkeypatch):
    from bsn.study import diagnostics

    runner = CliRunner()
    db = ResultsDB(tmp_path / "ws" / "results.db")
    for seed in (0, 1):
        # in the workspace's runs/ layout, but recorded relative to another working directory
        _bsn_run(tmp_path / "ws" / "runs" / "Hopper-v5" / "bsac" / f"seed{seed}-1000", seed=seed)
        _record_run(db, seed, 1000, f"elsewhere/runs/Hopper-v5/bsac/seed{seed}-1000")
    db.upsert_run(
        "Hopper-v5/sb3-sac/seed0/1000",
        env="Hopper-v5",
        algo="sb3-sac",
        seed=0,
        steps=1000,
        config={},
        versions={},
        status="finished",
    )
    monkeypatch.chdir(tmp_path)
    done = runner.invoke(app, ["results", "export", "--workspace", "ws", "--out", "docs"])
    assert done.exit_code == 0, done.output
    assert "Hopper-v5_tactics.csv: 8 rows of per-tactic entropy and temperature" in done.stdout
    rows = diagnostics.read(tmp_path / "docs" / "Hopper-v5_tactics.csv")
    assert {(r.algo, r.seed) for r in rows} == {("bsac", 0), ("bsac", 1)}  # the SB3 run has no tactics
    assert [r.entropy for r in rows if r.seed == 1 and r.tactic == "knee"] == pytest.approx([1.5, 1.875])

    drawn = runner.invoke(app, ["plot", "--from", "docs"])
    assert drawn.exit_code == 0, drawn.output
    assert (tmp_path / "docs" / "Hopper-v5_tactics.png").stat().st_size > 5000
    (tmp_path / "docs" / "Hopper-v5_tactics.png").unlink()
    (tmp_path / "docs" / "Hopper-v5_tactics.csv").write_text("algo,seed,step,tactic,entropy,alpha\n")
    no_rows = runner.invoke(app, ["plot", "--from", "docs"])
    assert no_rows.exit_code == 0 and "Hopper-v5_tactics.csv: no rows" in no_rows.stderr
    (tmp_path / "docs" / "Hopper-v5_tactics.csv").write_text("algo,seed,step,tactic,entropy,alpha\nbsac,0,500\n")
    short = runner.invoke(app, ["plot", "--from", "docs"])
    assert short.exit_code == 1 and "line 2: fewer cells than columns" in short.stderr
    (tmp_path / "docs" / "Hopper-v5_tactics.csv").unlink()
    asked = runner.invoke(app, ["plot", "--from", "docs", "--diagnostics"])
    assert asked.exit_code == 0 and "no Hopper-v5_tactics.csv in docs" in asked.stderr
    quiet = runner.invoke(app, ["plot", "--from", "docs"])
    assert quiet.exit_code == 0 and "tactics" not in quiet.stderr  # not asked: no file, no message
    assert not (tmp_path / "docs" / "Hopper-v5_tactics.png").exists()


def _record_run(db, seed, steps, run_dir, status="finished"):
    """A bsac run of Hopper-v5 in a results store, with one evaluation at step 1000."""
    rid = db.upsert_run(
        f"Hopper-v5/bsac/seed{seed}/{steps}",
        env="Hopper-v5",
        algo="bsac",
        seed=seed,
        steps=steps,
        config={},
        versions={},
        status=status,
        run_dir=run_dir,
    )
    db.add_eval(rid, 1000, [1.0, 2.0])


def _workspace_run(db, root, seed, steps, status="finished"):
    run_dir = _bsn_run(root / "runs" / "Hopper-v5" / "bsac" / f"seed{seed}-{steps}", seed=seed)
    _record_run(db, seed, steps, str(run_dir), status)
    return run_dir


def test_tactics_export_keeps_one_run_per_seed_and_leaves_unfinished_runs_out_when_asked(tmp_path):
    from bsn.study import diagnostics

    db = ResultsDB(tmp_path / "ws" / "results.db")
    small = _workspace_run(db, tmp_path / "ws", seed=0, steps=1000)
    large = _workspace_run(db, tmp_path / "ws", seed=0, steps=2000)  # the same seed, a larger budget
    (large / "metrics.csv").write_text((large / "metrics.csv").read_text().replace(",1.0,", ",7.0,"))
    _workspace_run(db, tmp_path / "ws", seed=1, steps=1000, status="interrupted")
    assert small != large
    _, count = diagnostics.export(db, tmp_path / "all", "Hopper-v5")
    rows = diagnostics.read(tmp_path / "all" / "Hopper-v5_tactics.csv")
    assert count == 8 and len({r.key for r in rows}) == 8  # one run per (algo, seed): no key twice
    assert [r.entropy for r in rows if r.seed == 0 and r.step == 1000] == pytest.approx([(0.75 + 7.0) / 2, 1.875])
    _, count = diagnostics.export(db, tmp_path / "done", "Hopper-v5", include_unfinished=False)
    assert count == 4 and {r.seed for r in diagnostics.read(tmp_path / "done" / "Hopper-v5_tactics.csv")} == {0}


def test_broken_run_files_are_messages_not_tracebacks(tmp_path):
    runner = CliRunner()
    db = ResultsDB(tmp_path / "ws" / "results.db")
    run_dir = _workspace_run(db, tmp_path / "ws", seed=0, steps=1000)
    metrics = (run_dir / "metrics.csv").read_text()
    lines = metrics.splitlines()
    cells = lines[-1].split(",")
    cells[lines[0].split(",").index("tactic/hip/entropy")] = "0.5e"  # a number cut off mid-write
    (run_dir / "metrics.csv").write_text("\n".join([*lines[:-1], ",".join(cells)]) + "\n")
    cut = runner.invoke(app, ["results", "export", "--workspace", str(tmp_path / "ws"), "--out", str(tmp_path / "d")])
    assert cut.exit_code == 1 and "metrics.csv:5:" in cut.stderr and "not a number" in cut.stderr, cut.output
    assert cut.exception is None or isinstance(cut.exception, SystemExit)
    (run_dir / "metrics.csv").write_text(metrics)
    (run_dir / "config.json").write_text('{"spec": {"name": "tiny"')
    broken = runner.invoke(
        app, ["results", "export", "--workspace", str(tmp_path / "ws"), "--out", str(tmp_path / "d")]
    )
    assert broken.exit_code == 1 and "config.json: not JSON" in broken.stderr, broken.output
    also = runner.invoke(app, ["results", "export", str(run_dir), "--env", "E", "--out", str(tmp_path / "d")])
    assert also.exit_code == 1 and "config.json: not JSON" in also.stderr, also.output
    (run_dir / "config.json").write_text('{"spec": {"name": "tiny", "train": [1]}, "seed": 0}')
    odd = runner.invoke(app, ["results", "export", "--workspace", str(tmp_path / "ws"), "--out", str(tmp_path / "d")])
    assert odd.exit_code == 1 and "spec.train is not a mapping" in odd.stderr, odd.output


def test_cli_export_of_train_run_directories(tmp_path):
    from bsn.storage.run_dir import write_json
    from bsn.study import diagnostics

    runs = []
    for seed in (0, 1):
        run = _bsn_run(tmp_path / f"run{seed}", seed)
        write_json(run / "versions.json", {"commit": f"abc{seed}"})
        (run / "evaluations.csv").write_text(
            f"step,mean_return,std_return,returns\n500,{seed + 1.5},0.5,{seed + 1} {seed + 2}\n1000,{seed + 3.0},0.0,{seed + 3}\n"
        )
        runs.append(str(run))
    runner = CliRunner()
    refused = runner.invoke(app, ["results", "export", *runs, "--out", str(tmp_path / "docs")])
    assert refused.exit_code == 1 and "needs one --env NAME" in refused.stderr
    done = runner.invoke(app, ["results", "export", *runs, "--env", "Walk", "--out", str(tmp_path / "docs")])
    assert done.exit_code == 0 and "Walk_evaluations.csv: 4 rows (4 new, 0 changed)" in done.stdout
    assert "Walk_tactics.csv: 8 rows of per-tactic entropy and temperature" in done.stdout
    tactic_rows = diagnostics.read(tmp_path / "docs" / "Walk_tactics.csv")
    assert {(r.algo, r.seed, r.step) for r in tactic_rows} == {("tiny", s, t) for s in (0, 1) for t in (500, 1000)}
    rows = evaluations.read(tmp_path / "docs" / "Walk_evaluations.csv")
    assert [(r.algo, r.seed, r.step, r.mean, r.returns, r.commit) for r in rows] == [
        ("tiny", 0, 500, 1.5, (1.0, 2.0), "abc0"),
        ("tiny", 0, 1000, 3.0, (3.0,), "abc0"),
        ("tiny", 1, 500, 2.5, (2.0, 3.0), "abc1"),
        ("tiny", 1, 1000, 4.0, (4.0,), "abc1"),
    ]
    not_a_run = runner.invoke(app, ["results", "export", str(tmp_path), "--env", "Walk", "--out", str(tmp_path / "d")])
    assert not_a_run.exit_code == 1 and "not a run directory" in not_a_run.stderr


def test_a_run_trained_with_set_exports_only_under_a_label_of_its_own(tmp_path):
    from bsn.spec import apply_overrides, load_spec
    from bsn.storage.run_dir import write_json

    text = "name: tiny\nrobot: {env: Hopper-v5}\ntactics: [{name: a, actuators: ['0..2']}]\n"
    (tmp_path / "tiny.yaml").write_text(text)
    spec = load_spec(tmp_path / "tiny.yaml")

    def run(name, changes):
        path = _bsn_run(tmp_path / name, seed=0)
        (path / "spec.yaml").write_text(text)
        trained = apply_overrides(spec, changes).model_dump(mode="json")
        write_json(path / "config.json", {"spec": trained, "seed": 0})
        (path / "evaluations.csv").write_text(f"step,mean_return,std_return,returns\n500,{len(name)},0,{len(name)}\n")
        return str(path)

    as_written = run("a", ["train.total_steps=5000", "train.eval_every=500"])  # options, not changes
    lower_lr = run("lower_lr", ["train.critic_lr=3e-4"])
    runner = CliRunner()
    out = ["--env", "Walk", "--out", str(tmp_path / "docs")]
    assert runner.invoke(app, ["results", "export", as_written, *out]).exit_code == 0
    refused = runner.invoke(app, ["results", "export", lower_lr, *out])
    assert refused.exit_code == 1
    assert f"{lower_lr} was trained with changes to its spec (critic_lr 0.001 -> 0.0003)" in refused.stderr
    assert f"LABEL={lower_lr}" in refused.stderr
    labelled = runner.invoke(app, ["results", "export", f"tiny_lr3e-4={lower_lr}", *out])
    assert labelled.exit_code == 0, labelled.stderr
    rows = evaluations.read(tmp_path / "docs" / "Walk_evaluations.csv")
    assert [(r.algo, r.seed, r.mean) for r in rows] == [("tiny", 0, 1.0), ("tiny_lr3e-4", 0, 8.0)]
    for bad in ("", "a,b"):
        refused = runner.invoke(app, ["results", "export", f"{bad}={lower_lr}", *out])
        assert refused.exit_code == 1 and f"{bad!r} before '=' is not a label" in refused.stderr


def test_what_counts_as_a_change_to_a_runs_spec(tmp_path):
    from bsn.spec import load_spec
    from bsn.storage.run_dir import RunDir, write_json

    text = "name: old\nrobot: {env: Hopper-v5}\ntactics: [{name: a, actuators: ['0..2']}]\n"
    run = RunDir(tmp_path / "old")
    run.path.mkdir()
    run.spec_yaml.write_text(text)
    # A run from before CrossQ was the default: its spec named no algorithm and it trained SAC, whose
    # values it recorded without the fields added since; today's default (CrossQ) is not a change.
    sac = load_spec(run.spec_yaml).train.model_dump(mode="json")
    sac |= {"actor_lr": 3e-4, "critic_lr": 3e-4, "alpha_lr": 3e-4, "critic_hidden": [256, 256]}
    for later in ("algorithm", "adam_betas", "policy_delay", "exploration_noise_beta"):
        sac.pop(later)
    write_json(run.config_file, {"spec": {"name": "old", "train": sac}, "seed": 0})
    assert run.overridden() == {}
    write_json(run.config_file, {"spec": {"name": "old", "train": {**sac, "gamma": 0.98}}, "seed": 0})
    assert run.overridden() == {"gamma": (0.99, 0.98)}
    # A spec.yaml today's code refuses: the export says so and how to go on, rather than a traceback.
    run.spec_yaml.write_text(text + "train: {no_such_field: 1}\n")
    refused = CliRunner().invoke(app, ["results", "export", str(run.path), "--env", "E", "--out", str(tmp_path / "d")])
    assert refused.exit_code == 1 and "its spec.yaml no longer validates" in refused.stderr
    assert f"export it as LABEL={run.path}" in refused.stderr
    # Trained from a Spec object (no spec.yaml): the recorded --set changes count, the options do not.
    run.spec_yaml.unlink()
    write_json(run.config_file, {"spec": {"name": "old", "train": sac}, "seed": 0, "overrides": {"tau": 0.01}})
    assert run.overridden() == {"tau": (None, 0.01)}


def test_export_of_two_run_directories_of_one_seed_is_refused(tmp_path):
    for name in ("a", "b"):
        _bsn_run(tmp_path / name, seed=0)
    with pytest.raises(evaluations.EvaluationsError, match="are both tiny seed 0"):
        evaluations.from_run_dirs([tmp_path / "a", tmp_path / "b"])


def test_runs_table_counts_seeds_hours_cpus_and_commits():
    from bsn.study.evaluations import RunRecord
    from bsn.study.report import runs_table

    records = [
        RunRecord("bsac", 0, 100_000, "finished", "h", "c1", 0.5, "Xeon"),
        RunRecord("bsac", 1, 100_000, "finished", "h", "c2", 0.75, "EPYC"),
        RunRecord("bsac", 2, 100_000, "running", "h", "c2", 0.25, "Xeon"),
        RunRecord("sac", 0, 100_000, "finished", "g", "c2", 0.25, "Xeon"),
    ]
    lines = runs_table("E", records).splitlines()
    assert lines[2] == "| bsac | 100,000 | 0 1 | 2 (running) | 1.5 | EPYC, Xeon | c1, c2 |"
    assert lines[3] == "| sac | 100,000 | 0 | - | 0.2 | Xeon | c2 |"
    assert runs_table("E", []) == ""


def test_finished_only_export_leaves_running_runs_out_of_both_files(tmp_path):
    db = _store(tmp_path / "results.db", _study(seeds=(0,), algos=("sac",)))
    running = db.upsert_run(
        "E/sac/seed1/100000", env="E", algo="sac", seed=1, steps=100_000, config={}, versions={}, status="running"
    )
    db.add_eval(running, 20_000, [1.0])
    result = CliRunner().invoke(
        app, ["results", "export", "--workspace", str(tmp_path), "--out", str(tmp_path / "d"), "--finished-only"]
    )
    assert result.exit_code == 0, result.output
    assert {r.seed for r in evaluations.read(tmp_path / "d" / "E_evaluations.csv")} == {0}
    assert [(r.seed, r.status) for r in evaluations.read_runs(tmp_path / "d" / "E_runs.csv")] == [(0, "finished")]


def test_figures_draw_a_workspace_and_its_csvs_and_report_through_log_and_warn(tmp_path):
    """The plotting behind `bsn plot`, without Typer: what it wrote goes to `log`, a reference that
    names no algorithm and an env with nothing to draw to `warn`."""
    from bsn.study import figures
    from bsn.study.evaluations import EvaluationsError, export, export_runs

    ws = tmp_path / "ws"
    _store(ws / "results.db", _study())
    logged, warned = [], []
    figures.from_workspace(ws, [], ws / "plots", ["sac", "x"], False, True, logged.append, warned.append)
    assert logged[0].startswith("| E |") and "| E against sac (3 seeds) |" in logged[0]
    assert logged[1] == "wrote " + ", ".join(str(ws / "plots" / n) for n in ("E.png", "E.svg", "E_seeds.png", "E.md"))
    assert warned == [
        "E: no algorithm labelled 'x', so no comparison table (--reference LABEL)",
        "E: no bsn run directory with per-tactic metrics here",
    ]
    export(ResultsDB(ws / "results.db"), tmp_path / "docs", "E")
    export_runs(ResultsDB(ws / "results.db"), tmp_path / "docs", "E")
    logged.clear(), warned.clear()
    figures.from_csvs([], tmp_path / "docs", ["other"], None, ["sac"], True, logged.append, warned.append)
    assert logged == [] and warned == []  # only the envs asked for
    figures.from_csvs([], tmp_path / "docs", [], None, ["sac"], True, logged.append, warned.append)
    assert (tmp_path / "docs" / "E.md").read_text() == (ws / "plots" / "E.md").read_text()
    assert warned == [f"E: no E_tactics.csv in {tmp_path / 'docs'} (bsn results export writes it from a workspace)"]
    with pytest.raises(EvaluationsError, match="no \\*_evaluations.csv here"):
        figures.from_csvs([], tmp_path / "ws", [], None, ["sac"], False, logged.append, warned.append)
