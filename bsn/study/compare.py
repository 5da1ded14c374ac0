"""`bsn compare`: bsn specs and SB3 baselines on the same env, budget, seeds and evaluation.

Runs are identified by env/algo/seed/steps. Rerunning skips finished runs, resumes
interrupted bsn runs exactly from their checkpoints and interrupted SB3 runs from theirs
(SB3's own save format, not bit-exact: see bsn.study.baselines). A finished run whose spec
has changed since is not skipped silently: it fails with a message. With `committed`, runs
recorded as finished in a folder of exported CSVs (bsn.study.evaluations) are skipped too,
so a study continued on a new machine runs only what git does not hold yet.
Every evaluation lands in the workspace's SQLite store as it happens.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from bsn.study.baselines import CHECKPOINT_EVERY
from bsn.study.jobs import Algo, CompareError, Job, parse_algos, plan, run_key
from bsn.study.pool import run_jobs
from bsn.study.results import ResultsDB
from bsn.study.stopping import ctrl_c_held, set_stop_requested

__all__ = ["Algo", "CompareError", "compare", "parse_algos", "plan", "run_key", "set_stop_requested"]


def _report_progress(db_path: Path, keys: list[str], since: float, every: float, log, stop: threading.Event) -> None:
    """Every `every` seconds, one line on the runs of this sweep that are under way."""
    db = ResultsDB(db_path)
    while not stop.wait(every):
        parts = []
        for key in keys:
            run = db.run(key)
            if run is None or run["status"] != "running" or run["updated"] < since:
                continue  # not started by this sweep (a stale 'running' row from a killed one)
            evals = db.evals(run["id"])
            where = (
                f"{evals[-1]['step']:,}/{run['steps']:,} steps, last eval {evals[-1]['mean']:.0f}"
                if evals
                else "started"
            )
            parts.append(f"{run['algo']} seed {run['seed']}: {where}")
        if parts:
            log("running: " + "; ".join(parts))


def compare(
    env: str,
    algos: list[Algo],
    seeds: list[int],
    steps: int,
    *,
    eval_every: int = 5_000,
    eval_episodes: int = 10,
    workspace: Path = Path("workspace"),
    workers: int = 1,
    threads: int | None = None,
    ray_address: str | None = None,
    use_ray: bool = False,
    sb3_checkpoint_every: int = CHECKPOINT_EVERY,
    progress_every: float = 300.0,
    precision: str = "float32",
    device: str = "auto",
    committed: Path | None = None,
    log: Callable[[str], None] = print,
) -> list[dict]:
    """Run every (algorithm, seed) job; returns their outcomes. Every `progress_every` seconds
    (0: never) a line says how far the runs under way have got. Jobs finished with the same spec in
    the exported CSVs under `committed` are not run (status "committed"). `threads` is each run's
    torch thread count; by default the cores not kept busy by other processes, shared among the
    workers (a study beside another one must not oversubscribe the cores)."""
    workspace = Path(workspace)
    if any(algo.sb3 for algo in algos):  # say it once, not once per failed job
        from bsn.extras import require

        require("stable_baselines3", purpose="the sb3-* baselines")
    # Planned first: a sweep refused for its specs or device writes nothing into the workspace.
    jobs = plan(
        env, algos, seeds, steps, eval_every, eval_episodes, workspace, threads, sb3_checkpoint_every, precision, device
    )
    ResultsDB(workspace / "results.db")  # create it before workers race to
    with _lock(workspace):  # held until this returns or the process ends
        log(f"{len(jobs)} runs ({len(algos)} algorithms x {len(seeds)} seeds, {steps} steps each) -> {workspace}")
        done, jobs = _split_committed(jobs, committed, log)
        threads = _threads_per_run(threads, workers, len(jobs), use_ray, log)
        jobs = [replace(job, threads=threads) for job in jobs]
        stop = threading.Event()
        if progress_every > 0:
            keys = [job.key for job in jobs]
            args = (workspace / "results.db", keys, time.time(), progress_every, log, stop)
            with ctrl_c_held():  # the progress thread must never take a Ctrl-C meant for this one
                threading.Thread(target=_report_progress, args=args, daemon=True).start()
        try:
            return done + run_jobs(jobs, workers, use_ray, ray_address, threads, log)
        finally:
            stop.set()


def _threads_per_run(threads: int | None, workers: int, jobs: int, use_ray: bool, log) -> int:
    """Each run's torch threads: `threads` if given; for local workers the cores other processes
    leave free, shared among the runs that will run at once; for Ray tasks (which may run on other
    machines, so this one's load says nothing) this machine's cores over `workers`."""
    from bsn.machine import thread_count, threads_per_worker, usable_cores

    at_once = max(1, min(workers, jobs))
    if threads is not None:
        why = f"{thread_count(threads)} per run (--threads)"
    elif use_ray:
        threads = max(1, usable_cores() // max(1, workers))
        why = f"{thread_count(threads)} and CPUs per Ray task"
    else:
        threads, why = threads_per_worker(at_once)
    if jobs:
        log(f"{'Ray tasks' if use_ray else f'{at_once} at a time'}; {why}")
    return threads


def _lock(workspace: Path):
    """An exclusive lock on the workspace: two compares on one workspace would run the same jobs into
    the same run directories. Released when the file closes, also when the process dies."""
    import fcntl

    handle = open(workspace / "compare.lock", "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        raise CompareError(f"{workspace}: another bsn compare is running on this workspace ({holder})") from None
    handle.truncate(0)
    handle.write(f"pid {os.getpid()}")
    handle.flush()
    return handle


def _split_committed(jobs: list[Job], committed: Path | None, log) -> tuple[list[dict], list[Job]]:
    """(outcomes of the jobs already finished in the committed CSVs, the jobs still to run)."""
    if committed is None or not jobs:
        return [], jobs
    from bsn.study.evaluations import EvaluationsError, committed_runs

    try:
        records = committed_runs(committed, jobs[0].env)
    except EvaluationsError as exc:
        raise CompareError(str(exc)) from None
    done, todo = [], []
    for job in jobs:
        key = job.key
        record = records.get((job.label, job.seed, job.steps))
        if record is not None and record.spec_hash == (job.spec_hash or ""):
            done.append({"key": key, "status": "committed"})
            continue
        if record is not None:
            log(f"{key}: its spec changed since the run in {committed} (spec hash {record.spec_hash}): running it")
        todo.append(job)
    if done:
        log(f"{len(done)} of {len(jobs)} runs are finished in {committed}: not run again")
    return done, todo
