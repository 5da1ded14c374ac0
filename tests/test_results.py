"""The results store under concurrent writers, and the report's statistics."""

import multiprocessing

import numpy as np

from bsn.study.report import Curves, bootstrap_ci, iqm, load_curves, table
from bsn.study.results import ResultsDB


def _writer(path, worker, n):
    db = ResultsDB(path)
    for k in range(n):
        run_id = db.upsert_run(
            f"env/algo{worker}/seed{k}/100",
            env="env",
            algo=f"algo{worker}",
            seed=k,
            steps=100,
            config={"k": k},
            versions={},
            status="running",
        )
        for step in range(0, 100, 10):
            db.add_eval(run_id, step, [float(worker), float(k), float(step)])
        db.set_status(run_id, "finished", wall_s=1.0)


def test_parallel_writers_do_not_corrupt_the_store(tmp_path):
    path = tmp_path / "results.db"
    ResultsDB(path)
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(path, w, 8)) for w in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    db = ResultsDB(path)
    runs = db.runs()
    assert len(runs) == 32 and {r["status"] for r in runs} == {"finished"}
    for run in runs:
        evals = db.evals(run["id"])
        assert [e["step"] for e in evals] == list(range(0, 100, 10))
        assert all(abs(e["mean"] - (int(run["algo"][-1]) + run["seed"] + e["step"]) / 3) < 1e-9 for e in evals)
    with db._connect() as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_iqm_and_bootstrap():
    assert iqm([1, 2, 3, 4, 100, -50, 5, 6]) == np.mean([2, 3, 4, 5])  # middle 50% of 8 values
    values = np.random.default_rng(0).normal(10, 1, size=(20, 3))
    low, high = bootstrap_ci(values)
    assert np.all(low < values.mean(0)) and np.all(values.mean(0) < high) and np.all(high - low < 2)


def test_curves_and_table(tmp_path):
    db = ResultsDB(tmp_path / "r.db")
    for algo, base in (("a", 100.0), ("b", 200.0)):
        for seed in range(3):
            rid = db.upsert_run(
                f"E/{algo}/{seed}",
                env="E",
                algo=algo,
                seed=seed,
                steps=300_000,
                config={},
                versions={},
                status="finished",
            )
            for step in (100_000, 200_000, 300_000):
                db.add_eval(rid, step, [base + seed + step / 1000])
    curves = load_curves(db, "E")
    assert isinstance(curves, Curves) and curves.returns["a"].shape == (3, 3)
    text = table(curves)
    assert "100,000 steps" in text and "300,000 steps" in text
    assert "| a | 3 | 201 [" in text and "(201)" in text
    # Last 20% of 300k: only the 300k evaluation is after 240k; seeds give 400, 401, 402.
    assert "evaluations in (240,000, 300,000]" in text
    assert text.splitlines()[2].endswith("| 401 [400, 402] (401) |")


def test_late_average_uses_every_evaluation_after_80_percent():
    steps = np.arange(1, 11) * 10_000  # 10k .. 100k
    returns = np.array([np.arange(1, 11) * 100.0, np.arange(1, 11) * 100.0 + 50])  # two seeds
    text = table(Curves("E", {"a": steps}, {"a": returns}))
    # (80k, 100k] holds 90k and 100k: seed 0 averages 950, seed 1 1,000; their mean is 975.
    assert "evaluations in (80,000, 100,000]" in text
    assert text.splitlines()[2].endswith("| 975 [950, 1000] (975) |")


def test_source_commit_names_the_checkout_and_marks_tracked_changes(tmp_path):
    import subprocess

    from bsn.storage.run_dir import package_versions, source_commit

    assert source_commit(tmp_path) == "unknown"  # not a git checkout
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    assert source_commit(tmp_path) == "unknown"  # no commit yet
    (tmp_path / "a.py").write_text("x = 1\n")
    subprocess.run([*git, "add", "a.py"], check=True)
    subprocess.run([*git, "commit", "-qm", "a"], check=True)
    head = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    (tmp_path / "untracked.txt").write_text("run output\n")
    assert source_commit(tmp_path) == head  # untracked files do not make it dirty
    (tmp_path / "a.py").write_text("x = 2\n")
    assert source_commit(tmp_path) == f"{head}-dirty"
    (tmp_path / "sub").mkdir()
    assert source_commit(tmp_path / "sub") == "unknown"  # inside some repository, but not its top: not bsn's own
    assert "commit" in package_versions()


def test_a_run_resumed_adds_its_time_and_a_rerun_of_another_spec_takes_its_hash(tmp_path):
    db = ResultsDB(tmp_path / "results.db")
    args = dict(env="E", algo="a", seed=0, steps=10, config={}, versions={}, status="running")
    run_id = db.upsert_run("E/a/seed0/10", spec_hash="old", **args)
    db.set_status(run_id, "interrupted", wall_s=60.0)
    assert db.upsert_run("E/a/seed0/10", spec_hash="old", **args) == run_id
    db.set_status(run_id, "finished", wall_s=30.0)  # the resumed session's time adds to the first's
    assert db.run("E/a/seed0/10")["wall_s"] == 90.0
    db.upsert_run("E/a/seed0/10", spec_hash="new", **args)  # the spec changed: a new run under the key
    row = db.run("E/a/seed0/10")
    assert row["spec_hash"] == "new" and row["wall_s"] is None and row["status"] == "running"


def test_a_csv_log_truncated_keeps_its_header_and_the_rows_up_to_the_step(tmp_path):
    from bsn.storage.run_dir import CsvLog, read_csv

    log = CsvLog(tmp_path / "evaluations.csv")
    log.truncate_after(0)  # no file yet: nothing happens
    assert not log.path.exists()
    log.write({"step": 100, "mean": 1.0})
    log.write({"step": 200, "mean": 2.0})
    CsvLog(log.path).truncate_after(150)  # a resumed run's log, opened from the file
    assert read_csv(log.path) == [{"step": "100", "mean": "1.0"}]
    CsvLog(log.path).truncate_after(50)  # every row goes; the header stays, so rows can follow
    CsvLog(log.path).truncate_after(10)  # a header alone (a stop between a first row's two writes)
    again = CsvLog(log.path)
    again.write({"step": 100, "mean": 3.0})
    assert read_csv(log.path) == [{"step": "100", "mean": "3.0"}]
    assert not (tmp_path / "evaluations.csv.tmp").exists()  # replaced whole, nothing left beside it
