"""`bsn compare` at toy scale: bsn specs and SB3 baselines, skip and resume, Ray."""

from pathlib import Path

import pytest
from typer.testing import CliRunner

from bsn.storage.run_dir import RunDir, read_csv, source_commit
from bsn.study.compare import CompareError, compare, parse_algos
from bsn.study.results import ResultsDB
from bsn_cli.main import app
from conftest import TINY_HOPPER

TINY = (
    TINY_HOPPER
    + """train: {random_steps: 100, learning_starts: 100, batch_size: 32, critic_hidden: [32, 32], checkpoint_every: 100}
"""
)


def test_parse_algos(write_spec):
    spec = write_spec(TINY)
    algos = parse_algos(f"bsac:{spec},sb3-sac,sb3-ppo")
    assert [a.label for a in algos] == ["bsac", "sb3-sac", "sb3-ppo"] and algos[1].sb3 == "sac"
    with pytest.raises(CompareError, match="use LABEL:SPEC.yaml"):
        parse_algos("sb3-a2c")
    with pytest.raises(CompareError, match="not found"):
        parse_algos("bsac:nowhere.yaml")


def test_compare_runs_skips_and_resumes(write_spec, tmp_path, monkeypatch):
    spec = write_spec(TINY)
    algos = parse_algos(f"bsac:{spec},sb3-ppo")
    ws = tmp_path / "ws"
    outcomes = compare("Hopper-v5", algos, [0], 200, eval_every=100, eval_episodes=1, workspace=ws, log=lambda *_: None)
    assert [o["status"] for o in outcomes] == ["finished", "finished"]
    db = ResultsDB(ws / "results.db")
    runs = {r["algo"]: r for r in db.runs()}
    assert [e["step"] for e in db.evals(runs["bsac"]["id"])] == [100, 200]
    assert [e["step"] for e in db.evals(runs["sb3-ppo"]["id"])] == [100, 200]  # PPO stops at the budget
    again = compare("Hopper-v5", algos, [0], 200, eval_every=100, eval_episodes=1, workspace=ws, log=lambda *_: None)
    assert [o["status"] for o in again] == ["skipped", "skipped"]
    # An interrupted bsn run resumes from its checkpoint.
    from bsn.training.trainer import Trainer

    original = Trainer._env_step
    seen = {}

    def interrupt(self):
        if self.step == 150:
            seen["row"] = dict(ResultsDB(ws / "results.db").run("Hopper-v5/bsac/seed1/200"))
            raise KeyboardInterrupt
        original(self)

    import bsn.study.job_runner as job_runner

    def ran_on(commit: str, cpu: str) -> None:  # the checkout and the machine a segment runs on
        monkeypatch.setattr(job_runner, "package_versions", lambda: {"commit": commit})
        monkeypatch.setattr(job_runner, "cpu_model", lambda: cpu)

    monkeypatch.setattr(Trainer, "_env_step", interrupt)
    ran_on("aaaaaaa", "CPU A")
    # A Ctrl-C stops the sweep, not only the run: seed 2's job after it never starts.
    with pytest.raises(KeyboardInterrupt):
        compare("Hopper-v5", algos[:1], [1, 2], 200, eval_every=100, eval_episodes=1, workspace=ws, log=lambda *_: None)
    assert db.run("Hopper-v5/bsac/seed1/200")["status"] == "interrupted" and db.run("Hopper-v5/bsac/seed2/200") is None
    # After its first evaluation a running run already holds its time so far (a killed one keeps it).
    assert seen["row"]["status"] == "running" and seen["row"]["wall_s"] > 0
    first_segment = db.run("Hopper-v5/bsac/seed1/200")["wall_s"]
    monkeypatch.setattr(Trainer, "_env_step", original)
    ran_on("bbbbbbb", "CPU B")
    resumed = compare(
        "Hopper-v5", algos[:1], [1], 200, eval_every=100, eval_episodes=1, workspace=ws, log=lambda *_: None
    )
    assert resumed[0]["status"] == "finished"
    run = db.run("Hopper-v5/bsac/seed1/200")
    assert [e["step"] for e in db.evals(run["id"])] == [100, 200]
    assert run["wall_s"] > first_segment >= seen["row"]["wall_s"]  # both sessions' time
    # Its record names both segments' checkouts and CPUs, and so do the exported table and report.
    import json

    from bsn.study.evaluations import runs_from_db
    from bsn.study.report import runs_table

    versions = json.loads(run["versions"])
    assert versions["commit"] == "aaaaaaa bbbbbbb" and versions["cpu"] == "CPU A + CPU B"
    (record,) = [r for r in runs_from_db(db, "Hopper-v5") if r.algo == "bsac" and r.seed == 1]
    assert record.commit == "aaaaaaa bbbbbbb" and record.cpu == "CPU A + CPU B"
    table = runs_table("Hopper-v5", [record])
    assert "| CPU A, CPU B | aaaaaaa, bbbbbbb |" in table
    # A run started again from scratch (no checkpoint) names only the checkout that ran it.
    ran_on("ccccccc", "CPU C")
    for saved in RunDir(run["run_dir"]).checkpoints():
        saved.unlink()
    db.set_status(run["id"], "interrupted")
    compare("Hopper-v5", algos[:1], [1], 200, eval_every=100, eval_episodes=1, workspace=ws, log=lambda *_: None)
    versions = json.loads(db.run("Hopper-v5/bsac/seed1/200")["versions"])
    assert versions["commit"] == "ccccccc" and versions["cpu"] == "CPU C"


def test_a_resumed_runs_record_keeps_its_segments_in_order():
    from bsn.study.job_runner import _with_earlier_segments as joined

    now = {"commit": "aaaaaaa", "cpu": "CPU A", "torch": "2.13.0"}
    assert joined(now, {"commit": "aaaaaaa", "cpu": "CPU A"}) == now  # resumed where it ran: no repeat
    back = joined(now, {"commit": "aaaaaaa bbbbbbb", "cpu": "CPU A + CPU B"})
    assert back["commit"] == "aaaaaaa bbbbbbb aaaaaaa" and back["cpu"] == "CPU A + CPU B + CPU A"
    assert joined(now, {})["commit"] == "unknown aaaaaaa"  # a record from before commits were kept


def test_a_study_continued_elsewhere_skips_the_runs_committed_and_reruns_a_changed_spec(write_spec, tmp_path):
    from bsn.study.evaluations import committed_runs, export, export_runs, read_runs

    spec = write_spec(TINY)
    quiet = dict(eval_every=100, eval_episodes=1, log=lambda *_: None)
    first = tmp_path / "machine1"
    compare("Hopper-v5", parse_algos(f"bsac:{spec}"), [0], 200, workspace=first, **quiet)
    db = ResultsDB(first / "results.db")
    export(db, tmp_path / "git", "Hopper-v5")
    export_runs(db, tmp_path / "git", "Hopper-v5")
    export_runs(db, tmp_path / "finished", "Hopper-v5", include_unfinished=False)
    assert read_runs(tmp_path / "finished" / "Hopper-v5_runs.csv") == read_runs(tmp_path / "git" / "Hopper-v5_runs.csv")
    (record,) = read_runs(tmp_path / "git" / "Hopper-v5_runs.csv")
    assert record.key == ("bsac", 0, 200) and record.status == "finished" and len(record.spec_hash) == 12
    assert (
        record.commit == source_commit()
        and record.cpu != "unknown"
        and db.run("Hopper-v5/bsac/seed0/200")["wall_s"] > 0
    )
    # A fresh machine: seed 0 is in git, seed 1 is not.
    lines = []
    protocol = dict(eval_every=100, eval_episodes=1, committed=tmp_path / "git", log=lines.append)
    second = compare("Hopper-v5", parse_algos(f"bsac:{spec}"), [0, 1], 200, workspace=tmp_path / "machine2", **protocol)
    assert [o["status"] for o in second] == ["committed", "finished"]
    assert "1 of 2 runs are finished in" in "\n".join(lines)
    # Without its final evaluation in git a run is not counted as committed.
    (tmp_path / "git" / "Hopper-v5_evaluations.csv").write_text(
        "".join(
            line
            for line in (tmp_path / "git" / "Hopper-v5_evaluations.csv").read_text().splitlines(keepends=True)
            if ",200," not in line
        )
    )
    assert committed_runs(tmp_path / "git", "Hopper-v5") == {}
    # The spec changed: the committed run is run again, and a workspace that finished it refuses to skip it.
    changed = write_spec(TINY.replace("batch_size: 32", "batch_size: 16"), "changed.yaml")
    export(db, tmp_path / "git", "Hopper-v5")
    lines.clear()
    rerun = compare("Hopper-v5", parse_algos(f"bsac:{changed}"), [0], 200, workspace=tmp_path / "machine3", **protocol)
    assert [o["status"] for o in rerun] == ["finished"] and "its spec changed since" in "\n".join(lines)
    (refused,) = compare("Hopper-v5", parse_algos(f"bsac:{changed}"), [0], 200, workspace=first, **quiet)
    assert refused["status"] == "failed" and "changed since this run finished" in refused["message"]


def test_runs_get_the_cores_other_processes_leave_free_unless_told(write_spec, tmp_path, monkeypatch):
    import bsn.study.compare as compare_module
    from bsn import machine

    planned = []

    def record(jobs, workers, *args):
        planned.append([job.threads for job in jobs])
        return [{"key": job.label, "status": "finished"} for job in jobs]

    monkeypatch.setattr(compare_module, "run_jobs", record)
    monkeypatch.setattr(machine, "usable_cores", lambda: 4)
    monkeypatch.setattr(machine, "busy_cores", lambda: 2.1)  # another study holds two of the four cores
    spec = write_spec(TINY)
    lines = []
    run = dict(eval_every=100, eval_episodes=1, workspace=tmp_path / "ws", log=lines.append)
    compare("Hopper-v5", parse_algos(f"bsac:{spec}"), [0, 1], 200, **run)
    assert planned[-1] == [2, 2]
    assert "1 at a time; 4 cores, ~2 kept busy by other processes: 2 torch threads per run" in lines
    compare("Hopper-v5", parse_algos(f"bsac:{spec}"), [0, 1, 2], 200, workers=2, **run)
    assert (
        planned[-1] == [1, 1, 1]
        and "2 at a time; 4 cores, ~2 kept busy by other processes: 1 torch thread per run" in lines
    )
    compare("Hopper-v5", parse_algos(f"bsac:{spec}"), [0], 200, workers=4, **run)  # one run: all the free cores
    assert planned[-1] == [2]
    compare("Hopper-v5", parse_algos(f"bsac:{spec}"), [0], 200, threads=3, **run)
    assert planned[-1] == [3] and "1 at a time; 3 torch threads per run (--threads)" in lines


def test_a_run_gets_the_threads_compare_chose_and_records_them(write_spec, tmp_path, monkeypatch):
    import json

    import torch

    from bsn import machine

    monkeypatch.setattr(machine, "usable_cores", lambda: 4)
    monkeypatch.setattr(machine, "busy_cores", lambda: 0.0)  # left to itself a run would take all four
    before = torch.get_num_threads()
    try:
        (outcome,) = compare(
            "Hopper-v5",
            parse_algos(f"bsac:{write_spec(TINY)}"),
            [0],
            200,
            threads=1,
            eval_every=100,
            eval_episodes=1,
            workspace=tmp_path / "ws",
            log=lambda *_: None,
        )
    finally:
        torch.set_num_threads(before)
    assert outcome["status"] == "finished"
    (row,) = ResultsDB(tmp_path / "ws" / "results.db").runs()
    config = json.loads((tmp_path / "ws" / "runs" / "Hopper-v5" / "bsac" / "seed0-200" / "config.json").read_text())
    assert config["threads"] == 1 and config["runtime"]["threads"] == 1
    assert json.loads(row["config"])["threads"] == 1  # SB3 runs, which keep no config.json, record it here too


def test_a_stop_requested_in_this_process_starts_no_run(write_spec, tmp_path):
    from bsn.study.compare import set_stop_requested

    set_stop_requested(True)  # what `bsn compare`'s SIGTERM handler does, in case its KeyboardInterrupt is lost
    try:
        (outcome,) = compare(
            "Hopper-v5", parse_algos(f"bsac:{write_spec(TINY)}"), [0], 200, workspace=tmp_path, log=lambda *_: None
        )
    finally:
        set_stop_requested(False)
    assert outcome["status"] == "not started"


def test_a_worker_stopped_by_the_sweep_keeps_saving_when_the_sweep_signal_arrives(write_spec, tmp_path, monkeypatch):
    """The sweep sets its stop flag, then signals each worker. A run that saw the flag first is
    writing its checkpoint when the signal lands: the signal must not cut that save short."""
    import signal

    import torch

    import bsn.storage.checkpoint as checkpoint
    from bsn.study import job_runner, jobs, stopping

    class StopAfter:  # the sweep's flag, 1 once the run has asked this many times (once a step)
        def __init__(self, asks: int):
            self.asks = asks

        @property
        def value(self) -> int:
            self.asks -= 1
            return int(self.asks < 0)

    save = checkpoint.save_atomic
    saved_steps = []

    def save_while_signalled(state, path):
        saved_steps.append(state["step"])
        signal.raise_signal(signal.SIGINT)  # the sweep's signal, arriving during the stop's save
        return save(state, path)

    monkeypatch.setattr(checkpoint, "save_atomic", save_while_signalled)
    monkeypatch.setattr(stopping, "_stopping", False)
    monkeypatch.setattr(stopping, "_stop_flag", None)  # worker_init sets both: undo it for the tests after
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    threads = torch.get_num_threads()  # the job sets its own
    try:
        stopping.worker_init(StopAfter(150))
        spec = write_spec(TINY.replace("checkpoint_every: 100", "checkpoint_every: 40000"))  # one save: the stop's
        (job,) = jobs.plan("Hopper-v5", parse_algos(f"bsac:{spec}"), [0], 1000, 500, 1, tmp_path / "ws", 1)
        try:
            outcome = job_runner.run_job(job)
        except KeyboardInterrupt:  # caught here: pytest would take it for a Ctrl-C and stop the suite
            pytest.fail("the sweep's signal cut the stop's checkpoint short")
    finally:
        torch.set_num_threads(threads)
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    assert outcome["status"] == "interrupted"
    from bsn.storage.checkpoint import step_of

    # asked once by run_job, then before every step: the 151st ask, True, comes at step 149
    (saved,) = RunDir(job.run_dir).checkpoints()
    assert saved_steps == [149] and step_of(saved) == 149  # the stop's save, and only it, made whole
    assert ResultsDB(tmp_path / "ws" / "results.db").runs()[0]["status"] == "interrupted"


def test_every_committed_study_run_is_still_found_by_a_shipped_spec(tmp_path):
    """The default algorithm changed from sac to crossq: the SAC study's specs name `algorithm: sac`, so
    their resolved specs, and the hashes `--committed docs/results` matches, are what they were."""
    from pathlib import Path

    from bsn.spec import load_spec
    from bsn.study.compare import plan
    from bsn.study.evaluations import read_runs

    repo = Path(__file__).resolve().parent.parent
    shipped = sorted((repo / "specs").rglob("*.yaml"))
    for runs_csv in sorted((repo / "docs" / "results").glob("*_runs.csv")):
        env = runs_csv.name.removesuffix("_runs.csv")
        records = read_runs(runs_csv)
        here = [f"s{i}:{p}" for i, p in enumerate(shipped) if load_spec(p).robot.env == env]
        baselines = sorted({r.algo for r in records if r.algo.startswith("sb3-")})
        hashes = {
            job.spec_hash for job in plan(env, parse_algos(",".join(here + baselines)), [0], 1, 5_000, 10, tmp_path, 1)
        }
        lost = sorted({(r.algo, r.spec_hash) for r in records if r.spec_hash not in hashes})
        assert records and not lost, (env, lost)


def test_what_makes_two_runs_the_same_run(write_spec, tmp_path):
    from bsn.study.compare import plan

    spec = write_spec(TINY)
    algos = parse_algos(f"bsac:{spec},sb3-sac")

    def hashes(**kwargs):
        args = dict(eval_every=100, eval_episodes=1, workspace=tmp_path, threads=1) | kwargs
        return [job.spec_hash for job in plan("Hopper-v5", algos, [0], 200, **args)]

    first = hashes()
    assert all(len(h) == 12 for h in first) and first[0] != first[1]
    assert hashes(device="cpu") == first  # where it runs does not change what it computes
    assert hashes(precision="bfloat16")[0] != first[0] and hashes(precision="bfloat16")[1] == first[1]
    assert all(a != b for a, b in zip(hashes(eval_episodes=2), first, strict=True))  # SB3 runs too
    changed = write_spec(TINY.replace("batch_size: 32", "batch_size: 16"), "changed.yaml")
    assert plan("Hopper-v5", parse_algos(f"bsac:{changed}"), [0], 200, 100, 1, tmp_path, 1)[0].spec_hash != first[0]


def test_an_unfinished_run_of_a_changed_spec_starts_again_and_the_old_one_is_kept_aside(
    write_spec, tmp_path, monkeypatch
):
    from bsn.training.trainer import Trainer

    spec = write_spec(TINY)
    quiet = dict(eval_every=100, eval_episodes=1, workspace=tmp_path / "ws", log=lambda *_: None)
    original = Trainer._env_step

    def interrupt(self):
        if self.step == 150:
            raise KeyboardInterrupt
        original(self)

    monkeypatch.setattr(Trainer, "_env_step", interrupt)
    with pytest.raises(KeyboardInterrupt):
        compare("Hopper-v5", parse_algos(f"bsac:{spec}"), [0], 200, **quiet)
    monkeypatch.setattr(Trainer, "_env_step", original)
    db = ResultsDB(tmp_path / "ws" / "results.db")
    first_dir, first_hash = (
        Path(db.run("Hopper-v5/bsac/seed0/200")["run_dir"]),
        db.run("Hopper-v5/bsac/seed0/200")["spec_hash"],
    )
    changed = write_spec(TINY.replace("batch_size: 32", "batch_size: 16"), "changed.yaml")
    lines = []
    assert (
        compare("Hopper-v5", parse_algos(f"bsac:{changed}"), [0], 200, **(quiet | {"log": lines.append}))[0]["status"]
        == "finished"
    )
    # the interrupted run of the old spec is not deleted: it lies beside the new one, checkpoint and all, and
    # the sweep says where
    aside = first_dir.with_name(f"{first_dir.name}.spec-{first_hash}")
    assert any(f"moved to {aside}" in line for line in lines), lines
    assert RunDir(aside).checkpoints() and RunDir(aside).config()["spec"]["train"]["batch_size"] == 32
    run = db.run("Hopper-v5/bsac/seed0/200")
    config = RunDir(run["run_dir"]).config()
    assert config["spec"]["train"]["batch_size"] == 16 and len(config.get("runtime_history", [])) <= 1  # not a resume
    assert [e["step"] for e in db.evals(run["id"])] == [100, 200]


def test_spec_for_another_env_is_refused(write_spec, tmp_path):
    spec = write_spec(TINY)
    with pytest.raises(CompareError, match="not --env Walker2d-v5"):
        compare("Walker2d-v5", parse_algos(f"bsac:{spec}"), [0], 100, workspace=tmp_path, log=lambda *_: None)


def test_cli_compare_runs_and_plot(write_spec, tmp_path):
    spec = write_spec(TINY)
    ws = tmp_path / "ws"
    runner = CliRunner()
    result = runner.invoke(
        app,
        [
            "compare",
            "--env",
            "Hopper-v5",
            "--algos",
            f"bsac:{spec},sb3-ppo",
            "--seeds",
            "2",
            "--steps",
            "200",
            "--eval-every",
            "100",
            "--eval-episodes",
            "1",
            "--workspace",
            str(ws),
            "--workers",
            "2",
        ],
    )
    assert result.exit_code == 0, result.output
    listing = runner.invoke(app, ["runs", "--workspace", str(ws), "--status", "finished"])
    assert listing.exit_code == 0 and listing.stdout.count("finish") >= 4
    plotted = runner.invoke(app, ["plot", "--workspace", str(ws)])
    assert plotted.exit_code == 0, plotted.output
    assert (ws / "plots" / "Hopper-v5.png").stat().st_size > 5000 and (ws / "plots" / "Hopper-v5.svg").exists()
    assert (ws / "plots" / "Hopper-v5_seeds.png").stat().st_size > 5000
    assert "| bsac | 2 |" in (ws / "plots" / "Hopper-v5.md").read_text()
    # The record for git: every evaluation with the commit that ran it, and the same report from it alone.
    exported = runner.invoke(app, ["results", "export", "--workspace", str(ws), "--out", str(tmp_path / "docs")])
    assert exported.exit_code == 0, exported.output
    rows = read_csv(tmp_path / "docs" / "Hopper-v5_evaluations.csv")
    assert len(rows) == 8 and {r["commit"] for r in rows} == {source_commit()}  # 2 algos x 2 seeds x 2 evals
    assert all(len(r["returns"].split()) == 1 for r in rows)
    redrawn = runner.invoke(app, ["plot", "--from", str(tmp_path / "docs")])
    assert redrawn.exit_code == 0, redrawn.output
    assert (tmp_path / "docs" / "Hopper-v5.md").read_text() == (ws / "plots" / "Hopper-v5.md").read_text()


def test_ray_local_instance(write_spec, tmp_path):
    ray = pytest.importorskip("ray")
    import os

    from bsn.machine import busy_cores

    # Ray starts its workers at nice 15: with no core free they barely run (13 minutes, then killed).
    # busy_cores counts the load on the cores this process may run on, so compare with those.
    cores, busy = len(os.sched_getaffinity(0)), busy_cores()
    if cores - busy < 0.5:
        pytest.skip(f"other processes keep {busy:.1f} of {cores} cores busy; Ray's niced workers would hang here")
    spec = write_spec(TINY)
    try:
        outcomes = compare(
            "Hopper-v5",
            parse_algos(f"bsac:{spec}"),
            [0, 1],
            150,
            eval_every=150,
            eval_episodes=1,
            workspace=tmp_path / "ws",
            use_ray=True,
            log=lambda *_: None,
        )
    finally:
        ray.shutdown()
    assert sorted(o["status"] for o in outcomes) == ["finished", "finished"]


@pytest.mark.parametrize(
    "stopped_in, at_step, evaluated_again",
    [
        ("the evaluation", 300, [300, 400]),  # redone: the model checkpointed at the stop is the one it was for
        ("the results store's write", 300, [300, 400]),  # the CSV row comes after it, so neither has 300
        ("the results store's write", 400, [400]),  # the last one: the resumed run only evaluates again
    ],
)
def test_interrupted_sb3_run_resumes_from_its_checkpoint(tmp_path, monkeypatch, stopped_in, at_step, evaluated_again):
    """A Ctrl-C during an evaluation or while it is recorded: the run saves a checkpoint at that step,
    and the resumed run fills the evaluation grid once, in the CSV and in the results store alike."""
    import bsn.study.baselines as baselines

    # A small replay buffer keeps the checkpoint small; everything else is the zoo's SAC.
    monkeypatch.setitem(baselines.ZOO, "sac", {**baselines.ZOO["sac"], "buffer_size": 2_000, "learning_starts": 100})
    evaluated, stop = [], [True]
    real_evaluate, real_add_eval = baselines.evaluate, ResultsDB.add_eval

    def evaluate(*args, **kw):
        if stop[0] and stopped_in == "the evaluation" and len(evaluated) == at_step // 100 - 1:
            raise KeyboardInterrupt
        evaluated.append(len(evaluated))
        return real_evaluate(*args, **kw)

    def add_eval(self, run_id, step, returns):
        if stop[0] and stopped_in != "the evaluation" and step == at_step:
            raise KeyboardInterrupt
        return real_add_eval(self, run_id, step, returns)

    monkeypatch.setattr(baselines, "evaluate", evaluate)
    monkeypatch.setattr(ResultsDB, "add_eval", add_eval)
    kw = dict(eval_every=100, eval_episodes=1, workspace=tmp_path / "ws", sb3_checkpoint_every=200, log=lambda *_: None)
    with pytest.raises(KeyboardInterrupt):
        compare("Hopper-v5", parse_algos("sb3-sac"), [0], 400, **kw)
    db = ResultsDB(tmp_path / "ws" / "results.db")
    run = db.run("Hopper-v5/sb3-sac/seed0/400")
    assert run["status"] == "interrupted"
    run_dir = tmp_path / "ws" / "runs" / "Hopper-v5" / "sb3-sac" / "seed0-400"
    ckpt, step = baselines.latest_checkpoint(run_dir)
    assert step == at_step and (ckpt / "replay_buffer.pkl").exists()  # saved at the stop, not at 200 before
    before = list(range(100, at_step, 100))
    assert [e["step"] for e in db.evals(run["id"])] == before
    assert [int(r["step"]) for r in read_csv(run_dir / "evaluations.csv")] == before

    evaluated.clear()
    stop[0] = False
    outcome = compare("Hopper-v5", parse_algos("sb3-sac"), [0], 400, **kw)
    assert outcome[0]["status"] == "finished"
    assert len(evaluated) == len(evaluated_again)  # training went on from the stop, not from 200
    assert [e["step"] for e in db.evals(run["id"])] == [100, 200, 300, 400]
    assert [r["step"] for r in read_csv(run_dir / "evaluations.csv")] == ["100", "200", "300", "400"]
    ckpt, step = baselines.latest_checkpoint(run_dir)  # a finished run keeps its final model, not its buffer
    assert step == 400 and (ckpt / "model.zip").exists() and not (ckpt / "replay_buffer.pkl").exists()


def test_sb3_run_killed_resumes_from_its_periodic_checkpoint_without_evaluating_twice(tmp_path, monkeypatch):
    """SIGKILL leaves only the checkpoint at 200, whose evaluation the CSV already has."""
    import bsn.study.baselines as baselines

    monkeypatch.setitem(baselines.ZOO, "sac", {**baselines.ZOO["sac"], "buffer_size": 2_000, "learning_starts": 100})
    real_save = baselines.save_checkpoint
    monkeypatch.setattr(  # killed: the stop's own checkpoint is never written
        baselines,
        "save_checkpoint",
        lambda m, n, d, step, **kw: real_save(m, n, d, step, **kw) if step == 200 else None,
    )
    kw = dict(eval_every=100, eval_episodes=1, eval_seed=7, checkpoint_every=200)
    log = tmp_path / "evaluations.csv"
    with pytest.raises(KeyboardInterrupt):  # stopped once 300 is evaluated
        baselines.train_sb3(
            "sac", "Hopper-v5", 0, 400, tmp_path, should_stop=lambda: log.exists() and len(read_csv(log)) == 3, **kw
        )
    assert [r["step"] for r in read_csv(tmp_path / "evaluations.csv")] == ["100", "200", "300"]
    found = baselines.latest_checkpoint(tmp_path)
    assert found[1] == 200
    monkeypatch.setattr(baselines, "save_checkpoint", real_save)
    records = baselines.train_sb3("sac", "Hopper-v5", 0, 400, tmp_path, resume_from=found, **kw)
    assert [r["step"] for r in records] == [300, 400]
    assert [r["step"] for r in read_csv(tmp_path / "evaluations.csv")] == ["100", "200", "300", "400"]


def test_sb3_run_asked_to_stop_saves_where_it_is_and_resumes_on_the_evaluation_grid(tmp_path, monkeypatch):
    import bsn.study.baselines as baselines
    from bsn.storage.run_dir import read_csv

    monkeypatch.setitem(baselines.ZOO, "sac", {**baselines.ZOO["sac"], "buffer_size": 2_000, "learning_starts": 100})
    asked = []

    def should_stop() -> bool:  # asked once a step: True at step 250, between two evaluations
        asked.append(1)
        return len(asked) >= 250

    kw = dict(eval_every=100, eval_episodes=1, eval_seed=7, checkpoint_every=10_000)
    with pytest.raises(KeyboardInterrupt):
        baselines.train_sb3("sac", "Hopper-v5", 0, 400, tmp_path, should_stop=should_stop, **kw)
    folder, step = baselines.latest_checkpoint(tmp_path)
    assert step == 250  # the step reached when asked; no periodic checkpoint came before it
    assert [r["step"] for r in read_csv(tmp_path / "evaluations.csv")] == ["100", "200"]

    records = baselines.train_sb3("sac", "Hopper-v5", 0, 400, tmp_path, resume_from=(folder, step), **kw)
    assert [r["step"] for r in records] == [300, 400]
    assert [r["step"] for r in read_csv(tmp_path / "evaluations.csv")] == ["100", "200", "300", "400"]


def test_sb3_checkpoint_restores_model_buffer_and_step(tmp_path):
    from bsn.study.baselines import latest_checkpoint, make_model, save_checkpoint

    params = {"learning_starts": 50, "buffer_size": 1_000}
    model, norm = make_model("sac", "Hopper-v5", 0, params)
    model.learn(120)
    save_checkpoint(model, norm, tmp_path, model.num_timesteps)
    folder, step = latest_checkpoint(tmp_path)
    loaded, _ = make_model("sac", "Hopper-v5", 0, params, resume_from=folder)
    assert step == loaded.num_timesteps == 120
    assert loaded.replay_buffer.size() == model.replay_buffer.size() == 120
    for a, b in zip(model.policy.state_dict().values(), loaded.policy.state_dict().values(), strict=True):
        assert (a == b).all()


def test_progress_lines_while_runs_are_under_way(write_spec, tmp_path):
    spec = write_spec(TINY)
    lines = []
    compare(
        "Hopper-v5",
        parse_algos(f"bsac:{spec}"),
        [0],
        300,
        eval_every=100,
        eval_episodes=1,
        workspace=tmp_path / "ws",
        progress_every=0.05,
        log=lines.append,
    )
    progress = [line for line in lines if line.startswith("running: ")]
    assert progress and all("bsac seed 0: " in line for line in progress)
    assert any("/300 steps, last eval " in line for line in progress)
    assert lines[-1].endswith("finished")  # the reporter stops with the sweep


def test_a_second_compare_on_a_busy_workspace_is_refused(write_spec, tmp_path):
    import fcntl

    ws = tmp_path / "ws"
    ws.mkdir()
    with open(ws / "compare.lock", "a+") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.write("pid 4242")
        held.flush()
        # flock locks are per open file: a second open in this process conflicts like another process
        with pytest.raises(CompareError, match=r"another bsn compare is running on this workspace \(pid 4242\)"):
            compare("Hopper-v5", parse_algos(f"bsac:{write_spec(TINY)}"), [0], 100, workspace=ws, log=lambda *_: None)
    outcomes = compare(
        "Hopper-v5",
        parse_algos(f"bsac:{write_spec(TINY)}"),
        [0],
        100,
        eval_every=100,
        eval_episodes=1,
        workspace=ws,
        log=lambda *_: None,
    )
    assert outcomes[0]["status"] == "finished"  # the lock went with its holder


def test_sigterm_stops_a_parallel_sweep_with_checkpoints_and_starts_nothing_new(write_spec, tmp_path):
    """`timeout`, `kill` or a batch scheduler sends SIGTERM to `bsn compare` alone: the runs under
    way in its workers save a checkpoint and are marked interrupted, the jobs not begun never start,
    and the command exits 130; rerunning it resumes them."""

    from bsn.storage.checkpoint import step_of

    # no periodic checkpoint before the end: the one found afterwards is the stop's
    spec = write_spec(TINY.replace("checkpoint_every: 100", "checkpoint_every: 40000"))
    ws = tmp_path / "ws"
    proc = _start_sweep(spec, ws, "--eval-every", "500")
    try:
        stderr = _stop_after(
            proc, evaluations_of=[ws / "runs" / "Hopper-v5" / "bsac" / f"seed{s}-50000" for s in (0, 1)]
        )
    finally:  # never leave a sweep running on the CI machine's cores
        _kill_group(proc)
    assert proc.returncode == 130, stderr
    assert "rerun the same command to resume" in stderr and "Traceback" not in stderr
    db = ResultsDB(ws / "results.db")
    for seed in (0, 1):
        run = db.run(f"Hopper-v5/bsac/seed{seed}/50000")
        assert run["status"] == "interrupted", (dict(run), stderr)
        saved = RunDir(run["run_dir"]).checkpoints()
        assert len(saved) == 1 and 1000 <= step_of(saved[0]) < 50000  # written at the stop
    assert db.run("Hopper-v5/bsac/seed2/50000") is None  # queued, never begun
    assert not (ws / "runs" / "Hopper-v5" / "bsac" / "seed2-50000").exists()


def test_ctrl_c_while_the_workers_start_stops_the_sweep_without_tracebacks(write_spec, tmp_path):
    """A Ctrl-C in the seconds the workers spend importing torch: no traceback from each, no run
    begun after it, exit 130."""
    import os
    import signal
    import time

    spec = write_spec(TINY)
    ws = tmp_path / "ws"
    proc = _start_sweep(spec, ws)
    try:
        deadline = time.monotonic() + 300  # a hang guard: on a loaded machine starting them can take minutes
        while len(_workers_of(proc.pid)) < 2:
            assert proc.poll() is None, f"exited {proc.returncode} before starting its workers"
            assert time.monotonic() < deadline, "no workers in time"
            time.sleep(0.05)
        time.sleep(0.5)  # past the milliseconds of starting them: the next test holds that window
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        stderr = proc.communicate(timeout=300)[1]  # the workers still starting up answer first
    finally:
        _kill_group(proc)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "rerun the same command to resume" in stderr, stderr
    assert not (ws / "runs").exists() or not any((ws / "runs").rglob("evaluations.csv"))


# Sends a terminal's Ctrl-C (SIGINT to the whole process group) right after the first worker process
# has started, while the sweep is still starting the second: the window in which it is held.
CTRL_C_AS_THE_FIRST_WORKER_STARTS = """
import os, signal, sys
from multiprocessing.context import SpawnProcess
start = SpawnProcess.start
def start_then_ctrl_c(self):
    start(self)
    if not getattr(SpawnProcess, "signalled", False):
        SpawnProcess.signalled = True
        os.killpg(0, signal.SIGINT)
SpawnProcess.start = start_then_ctrl_c
from bsn_cli.main import app
sys.argv[0] = "bsn"
app()
"""


def test_a_ctrl_c_while_the_sweep_starts_its_workers_is_held_not_lost(write_spec, tmp_path):
    """The sweep blocks Ctrl-C while it starts its workers (they inherit the block until their
    handler is set): one that lands in that window stops the sweep as soon as the window closes,
    in the sweep and in every worker, with no traceback and no run begun; ignored, it was lost and
    the sweep ran on."""
    spec = write_spec(TINY)
    ws = tmp_path / "ws"
    proc = _start_sweep(spec, ws, script=CTRL_C_AS_THE_FIRST_WORKER_STARTS)
    try:
        stderr = proc.communicate(timeout=300)[1]  # a sweep that lost the Ctrl-C runs 3 x 50k steps
    finally:
        _kill_group(proc)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "rerun the same command to resume" in stderr, stderr
    assert not (ws / "runs").exists() or not any((ws / "runs").rglob("evaluations.csv"))


def _start_sweep(spec, ws, *options: str, script: str | None = None):
    """`bsn compare` (or `script`, which runs it) of three 50k-step seeds of `spec` on 2 workers, in a process group of its own
    (as a terminal's Ctrl-C reaches a command), with Ctrl-C not ignored (a shell's background jobs
    ignore it, and what is ignored is inherited)."""
    import os
    import signal
    import subprocess
    import sys

    command = [sys.executable, *(["-c", script] if script else ["-m", "bsn_cli.main"])]
    command += ["compare", "--env", "Hopper-v5", "--seeds", "3"]
    command += ["--steps", "50000", "--workers", "2", "--algos", f"bsac:{spec}", "--workspace", str(ws)]
    command += ["--eval-episodes", "1", "--progress-every", "0", *options]
    return subprocess.Popen(
        command,
        cwd=ws.parent,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _workers_of(pid: int) -> list[int]:
    """The pids of a process's multiprocessing workers (not its resource tracker)."""
    from pathlib import Path

    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return []
    workers = []
    for child in children:
        try:
            if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                workers.append(int(child))
        except OSError:
            pass
    return workers


def _stop_after(proc, evaluations_of, deadline_s=300):
    """SIGTERM once every run directory given has two evaluations; the command's stderr."""
    import signal
    import time

    deadline = time.monotonic() + deadline_s
    files = [folder / "evaluations.csv" for folder in evaluations_of]
    while not all(f.exists() and len(f.read_text().splitlines()) > 2 for f in files):
        assert proc.poll() is None, f"exited {proc.returncode} before the runs got going"
        assert time.monotonic() < deadline, "the runs did not reach two evaluations in time"
        time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    return proc.communicate(timeout=deadline_s)[1]


def _kill_group(proc):
    """SIGKILL the sweep's whole process group: its workers too, even where the sweep itself has
    exited (a worker left behind would take the cores of the tests after it)."""
    import os
    import signal

    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:  # the group is gone
        pass
    proc.wait()


def test_a_spec_of_a_model_file_is_refused_with_what_to_do(tmp_path):
    from bsn.study.compare import CompareError, parse_algos, plan
    from conftest import ROOT

    spec = ROOT / "examples" / "new_robot" / "quadruped_walk.yaml"
    with pytest.raises(CompareError, match="its robot is a urdf file with a task, not a Gymnasium env"):
        plan("Hopper-v5", parse_algos(f"q:{spec}"), [0], 100, 50, 1, tmp_path, 1)
    with pytest.raises(CompareError, match="not a Gymnasium env"):  # refused before anything is written
        compare("Hopper-v5", parse_algos(f"q:{spec}"), [0], 100, workspace=tmp_path / "ws", log=lambda *_: None)
    assert not (tmp_path / "ws").exists()
