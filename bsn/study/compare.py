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

import hashlib
import json
import os
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path

from bsn.errors import BsnError
from bsn.machine import cpu_model
from bsn.storage import checkpoint
from bsn.storage.run_dir import RunDir, package_versions
from bsn.study.baselines import CHECKPOINT_EVERY
from bsn.study.evaluations import SEGMENT_SEPARATORS
from bsn.study.results import ResultsDB
from bsn.training.evaluation import EVAL_SEED_OFFSET

SB3_ALGOS = ("sac", "td3", "ddpg", "ppo", "crossq")


class CompareError(BsnError, ValueError):
    pass


@dataclass(frozen=True)
class Algo:
    label: str  # "bsac", "sac", "sb3-td3", ...
    spec_path: str | None = None  # bsn spec, or None for an SB3 baseline

    @property
    def sb3(self) -> str | None:
        return self.label[4:] if self.spec_path is None else None


def parse_algos(text: str) -> list[Algo]:
    """'bsac:specs/hopper_3p.yaml,sb3-sac,sb3-td3' -> Algo list."""
    algos = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        label, sep, path = item.partition(":")
        if sep:
            if not Path(path).is_file():
                raise CompareError(f"--algos {item!r}: spec file {path} not found")
            algos.append(Algo(label, path))
        elif label.startswith("sb3-") and label[4:] in SB3_ALGOS:
            algos.append(Algo(label))
        else:
            raise CompareError(
                f"--algos {item!r}: use LABEL:SPEC.yaml or one of {', '.join('sb3-' + a for a in SB3_ALGOS)}"
            )
    if not algos:
        raise CompareError("--algos: nothing to run; give LABEL:SPEC.yaml or sb3-ALGO, comma-separated")
    if len({a.label for a in algos}) != len(algos):
        raise CompareError("--algos: labels must be unique")
    return algos


def run_key(env: str, label: str, seed: int, steps: int) -> str:
    return f"{env}/{label}/seed{seed}/{steps}"


def plan(
    env: str,
    algos: list[Algo],
    seeds: list[int],
    steps: int,
    eval_every: int,
    eval_episodes: int,
    workspace: Path,
    threads: int | None,
    sb3_checkpoint_every: int = CHECKPOINT_EVERY,
    precision: str = "float32",
    device: str = "auto",
) -> list[dict]:
    """One picklable job per (algorithm, seed). Every bsn run of a comparison uses `precision` (float32
    unless asked otherwise), so a sweep spread over machines with and without native bf16 is not
    confounded by it."""
    from bsn.spec import OverrideError, apply_overrides, load_spec
    from bsn.training.runtime import DeviceError, resolve_device

    try:
        resolve_device(device)  # fail once here, not in every job
    except DeviceError as exc:
        raise CompareError(str(exc)) from None

    hashes = {}
    train_overrides = {"precision": precision, "device": device}
    for algo in algos:
        # What makes two runs of a label the same run, wherever they ran: the resolved spec (or the SB3
        # algorithm) and the evaluation protocol; not the device, which changes speed, not results.
        what = {"eval_every": eval_every, "eval_episodes": eval_episodes}
        if algo.spec_path is not None:
            spec = load_spec(algo.spec_path)
            if spec.robot.env is None:
                kind = "urdf" if spec.robot.urdf is not None else "mjcf"
                raise CompareError(
                    f"{algo.spec_path}: its robot is a {kind} file with a task, not a Gymnasium env; bsn compare runs "
                    "env specs (train this one with bsn train, a seed per run)"
                )
            if spec.robot.env != env:
                raise CompareError(f"{algo.spec_path}: its robot is {spec.robot.env!r}, not --env {env}")
            try:
                spec = apply_overrides(spec, train_overrides)
            except OverrideError as exc:
                raise CompareError(str(exc)) from None
            what["spec"] = spec.model_dump(mode="json")
            what["spec"]["train"] = spec.train.identity()
        else:
            what["sb3"] = algo.sb3
        hashes[algo.label] = hashlib.sha1(json.dumps(what, sort_keys=True).encode()).hexdigest()[:12]
    jobs = []
    for seed in seeds:  # seed-major: a sweep cut short still has every algorithm on the first seeds
        for algo in algos:
            jobs.append(
                {
                    "env": env,
                    "label": algo.label,
                    "spec_path": algo.spec_path,
                    "sb3": algo.sb3,
                    "seed": seed,
                    "steps": steps,
                    "eval_every": eval_every,
                    "eval_episodes": eval_episodes,
                    "spec_hash": hashes.get(algo.label),
                    "workspace": str(workspace),
                    "threads": threads,
                    "sb3_checkpoint_every": sb3_checkpoint_every,
                    "train_overrides": train_overrides,
                    "run_dir": str(workspace / "runs" / env / algo.label / f"seed{seed}-{steps}"),
                }
            )
    return jobs


# A worker process's state for a clean stop (Ctrl-C, or SIGTERM from `timeout` or a batch
# scheduler): the first signal interrupts the run under way, which saves a checkpoint; later ones
# are ignored, so they cannot cut that checkpoint short; a job handed over after it never starts.
_stopping = False
_running = False
# A byte the sweep sets to 1 when it stops: a worker still starting up ignores Ctrl-C (see
# _run_in_pool), so the signal the sweep sends it may be lost; this tells it too. Shared memory
# read without a lock: a signal landing mid-read cannot leave it in a wrong state, as it can a
# multiprocessing Event's semaphore.
_stop_flag = None
# Seconds a stopping sweep gives its workers to see the flag before it signals them.
STOP_GRACE_S = 5.0


def _on_stop_signal(signum, frame) -> None:
    global _stopping
    if _stopping:
        return
    _stopping = True
    if _running:
        raise KeyboardInterrupt


def set_stop_requested(stop: bool) -> None:
    """Ask the runs of this process to stop at their next step (True), or clear that (False). A
    signal handler's KeyboardInterrupt can be swallowed by library code; this flag cannot."""
    global _stopping
    _stopping = stop


def _stop_asked() -> bool:
    global _stopping
    if not _stopping and _stop_flag is not None and _stop_flag.value:
        # A run that stops on the flag saves its checkpoint next; the signal the sweep sends right
        # after setting it must find the stop recorded, or its KeyboardInterrupt cuts that save
        # short (the run is then marked interrupted with no checkpoint of its stop).
        _stopping = True
    return _stopping


def _worker_init(stop_flag=None) -> None:
    import signal

    global _stop_flag
    _stop_flag = stop_flag
    signal.signal(signal.SIGINT, _on_stop_signal)
    signal.signal(signal.SIGTERM, _on_stop_signal)
    # A worker starts with Ctrl-C blocked (_ctrl_c_held): one that arrived since is delivered here.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def run_job(job: dict) -> dict:
    """Run (or skip, or resume) one job; safe in a worker process or a Ray task."""
    global _running
    key = run_key(job["env"], job["label"], job["seed"], job["steps"])
    if _stop_asked():
        return {"key": key, "status": "not started"}
    _running = True
    try:
        return _run_job(job)
    finally:
        _running = False


def _run_job(job: dict) -> dict:
    import torch

    torch.set_num_threads(job["threads"])
    db = ResultsDB(Path(job["workspace"]) / "results.db")
    key = run_key(job["env"], job["label"], job["seed"], job["steps"])
    existing = db.run(key)
    changed = existing is not None and existing["spec_hash"] != job["spec_hash"]
    if existing is not None and existing["status"] == "finished":
        if changed:
            return {
                "key": key,
                "status": "failed",
                "message": f"the spec {job['spec_path']} changed since this run finished (spec hash "
                f"{existing['spec_hash']} -> {job['spec_hash']}): give it a new label, or remove {job['run_dir']} "
                "and its row to run it again",
            }
        return {"key": key, "status": "skipped"}
    keys = ("env", "label", "spec_path", "sb3", "seed", "steps", "eval_every", "eval_episodes", "threads")
    config = {k: job[k] for k in keys}  # threads: this segment's (a resumed bsn run keeps its recorded count)
    versions = package_versions() | {"cpu": cpu_model()}
    if existing is not None and not changed and _resumable(job):
        versions = _with_earlier_segments(versions, json.loads(existing["versions"] or "{}"))
    run_id = db.upsert_run(
        key,
        env=job["env"],
        algo=job["label"],
        seed=job["seed"],
        steps=job["steps"],
        config=config,
        versions=versions,
        status="running",
        spec_hash=job["spec_hash"],
        run_dir=job["run_dir"],
    )
    clock = _Clock()

    def record(evaluation: dict) -> None:
        db.add_eval(run_id, evaluation["step"], evaluation["returns"])
        # the time so far, at every evaluation: a run killed with its machine keeps all but the last bit
        db.set_status(run_id, "running", wall_s=clock.lap())

    run_dir = Path(job["run_dir"])
    if changed and run_dir.exists():  # an unfinished run of another spec: start again, do not resume it
        import shutil

        shutil.rmtree(run_dir)
    if changed:
        db.clear_evals_after(run_id, -1)
    try:
        if job["sb3"] is None:
            from bsn.training.trainer import resume, train

            overrides = {"eval_every": job["eval_every"], "eval_episodes": job["eval_episodes"]}
            overrides |= job.get("train_overrides", {})
            if _resumable(job):
                step = checkpoint.step_of(RunDir(run_dir).checkpoints()[-1])
                db.clear_evals_after(run_id, step)
                result = resume(run_dir, progress=False, log=lambda *_: None, on_eval=record, should_stop=_stop_asked)
            else:
                if run_dir.exists():
                    import shutil

                    shutil.rmtree(run_dir)  # started but never checkpointed: start again
                result = train(
                    job["spec_path"],
                    steps=job["steps"],
                    seed=job["seed"],
                    run_dir=run_dir,
                    threads=job["threads"],
                    overrides=overrides,
                    progress=False,
                    log=lambda *_: None,
                    on_eval=record,
                    should_stop=_stop_asked,
                )
            status = "finished" if result.status == "finished" else "interrupted"
        else:
            from bsn.study.baselines import latest_checkpoint, train_sb3

            found = latest_checkpoint(run_dir)
            db.clear_evals_after(run_id, found[1] if found else -1)  # no checkpoint: start from scratch
            train_sb3(
                job["sb3"],
                job["env"],
                job["seed"],
                job["steps"],
                run_dir,
                job["eval_every"],
                job["eval_episodes"],
                job["seed"] + EVAL_SEED_OFFSET,
                on_eval=record,
                checkpoint_every=job["sb3_checkpoint_every"],
                resume_from=found,
                should_stop=_stop_asked,
            )
            status = "finished"
    except KeyboardInterrupt:
        db.set_status(run_id, "interrupted", wall_s=clock.lap())
        raise
    except Exception as exc:  # one failed run must not stop the sweep
        db.set_status(run_id, "failed", wall_s=clock.lap(), message=f"{type(exc).__name__}: {exc}")
        return {"key": key, "status": "failed", "message": str(exc)}
    db.set_status(run_id, status, wall_s=clock.lap())
    return {"key": key, "status": status}


def _resumable(job: dict) -> bool:
    """Does the job's run directory hold a checkpoint to go on from?"""
    if job["sb3"] is None:
        files = RunDir(job["run_dir"])
        return files.exists() and bool(files.checkpoints())
    from bsn.study.baselines import latest_checkpoint

    return latest_checkpoint(Path(job["run_dir"])) is not None


def _with_earlier_segments(versions: dict, before: dict) -> dict:
    """This segment's versions, with the commits and CPUs of the segments before it kept in front."""
    joined = dict(versions)
    for field, sep in SEGMENT_SEPARATORS.items():
        segments = [v for v in str(before.get(field) or "unknown").split(sep) if v]
        now = str(versions.get(field) or "unknown")
        if segments[-1] != now:  # A, B, A stays in order: "A B A"
            segments.append(now)
        joined[field] = sep.join(segments)
    return joined


class _Clock:
    """Seconds since the last lap (ResultsDB.set_status adds them up)."""

    def __init__(self):
        self.last = time.perf_counter()

    def lap(self) -> float:
        now = time.perf_counter()
        elapsed, self.last = now - self.last, now
        return elapsed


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
    ResultsDB(workspace / "results.db")  # create it before workers race to
    with _lock(workspace):  # held until this returns or the process ends
        jobs = plan(
            env,
            algos,
            seeds,
            steps,
            eval_every,
            eval_episodes,
            workspace,
            threads,
            sb3_checkpoint_every,
            precision,
            device,
        )
        log(f"{len(jobs)} runs ({len(algos)} algorithms x {len(seeds)} seeds, {steps} steps each) -> {workspace}")
        done, jobs = _split_committed(jobs, committed, log)
        threads = _threads_per_run(threads, workers, len(jobs), use_ray, log)
        for job in jobs:
            job["threads"] = threads
        stop = threading.Event()
        if progress_every > 0:
            keys = [run_key(j["env"], j["label"], j["seed"], j["steps"]) for j in jobs]
            args = (workspace / "results.db", keys, time.time(), progress_every, log, stop)
            with _ctrl_c_held():  # the progress thread must never take a Ctrl-C meant for this one
                threading.Thread(target=_report_progress, args=args, daemon=True).start()
        try:
            return done + _run_jobs(jobs, workers, use_ray, ray_address, threads, log)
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


def _split_committed(jobs: list[dict], committed: Path | None, log) -> tuple[list[dict], list[dict]]:
    """(outcomes of the jobs already finished in the committed CSVs, the jobs still to run)."""
    if committed is None or not jobs:
        return [], jobs
    from bsn.study.evaluations import EvaluationsError, committed_runs

    try:
        records = committed_runs(committed, jobs[0]["env"])
    except EvaluationsError as exc:
        raise CompareError(str(exc)) from None
    done, todo = [], []
    for job in jobs:
        key = run_key(job["env"], job["label"], job["seed"], job["steps"])
        record = records.get((job["label"], job["seed"], job["steps"]))
        if record is not None and record.spec_hash == (job["spec_hash"] or ""):
            done.append({"key": key, "status": "committed"})
            continue
        if record is not None:
            log(f"{key}: its spec changed since the run in {committed} (spec hash {record.spec_hash}): running it")
        todo.append(job)
    if done:
        log(f"{len(done)} of {len(jobs)} runs are finished in {committed}: not run again")
    return done, todo


def _run_jobs(jobs: list[dict], workers: int, use_ray: bool, ray_address: str | None, threads: int, log) -> list[dict]:
    outcomes = []
    if use_ray:
        from bsn.extras import require

        require("ray", purpose="--ray")
        import ray

        ray.init(address=ray_address, ignore_reinit_error=True, log_to_driver=False)
        remote = ray.remote(num_cpus=threads)(run_job)
        pending = [remote.remote(job) for job in jobs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            outcomes.append(ray.get(done[0]))
            log(f"[{len(outcomes)}/{len(jobs)}] {outcomes[-1]['key']}: {outcomes[-1]['status']}")
    elif workers <= 1:
        for job in jobs:
            outcomes.append(run_job(job))
            log(f"[{len(outcomes)}/{len(jobs)}] {outcomes[-1]['key']}: {outcomes[-1]['status']}")
            if outcomes[-1]["status"] == "interrupted":  # the trainer caught a Ctrl-C: stop the sweep
                raise KeyboardInterrupt
    else:
        _run_in_pool(jobs, workers, outcomes, log)
    return outcomes


@contextmanager
def _ctrl_c_held():
    """A Ctrl-C (SIGINT) that lands in here is held, not lost: it takes effect on leaving, in this
    process and in the processes started in here, which inherit the blocked signal mask and see it
    once _worker_init has set their handler (one landing while a worker imports torch would
    otherwise print a traceback from each). Threads started in here inherit the block too. The
    signal may still reach another thread of this process, whose handler then runs in the main
    thread: meanwhile that handler only records it, so no KeyboardInterrupt cuts a start-up short.
    SIGTERM is left alone."""
    import signal

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # Started later, multiprocessing's resource tracker would unblock SIGINT here as it starts.
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    arrived = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: arrived.append(signum))
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # one pending goes to `previous` now
        if arrived:
            signal.raise_signal(signal.SIGINT)


def _run_in_pool(jobs: list[dict], workers: int, outcomes: list[dict], log) -> None:
    """The jobs on `workers` processes. On a Ctrl-C or SIGTERM (KeyboardInterrupt here) the jobs not
    begun are cancelled, the runs under way are interrupted, save their checkpoints and are marked
    interrupted, and KeyboardInterrupt goes on up once they have."""
    import multiprocessing
    import signal
    from concurrent.futures import ProcessPoolExecutor, as_completed, wait

    context = multiprocessing.get_context("spawn")
    stop_flag = context.RawValue("b", 0)
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_worker_init, initargs=(stop_flag,))
    futures = []
    try:
        with _ctrl_c_held():  # the pool starts its workers (and its manager thread) as jobs are submitted
            futures = [pool.submit(run_job, job) for job in jobs]
        for future in as_completed(futures):
            outcomes.append(future.result())
            log(f"[{len(outcomes)}/{len(jobs)}] {outcomes[-1]['key']}: {outcomes[-1]['status']}")
            if outcomes[-1]["status"] in ("interrupted", "not started"):  # a worker was signalled alone
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        stop_flag.value = 1  # the workers first: nothing below can keep them from learning of the stop
        # Until they have saved and recorded their runs (and the workspace lock goes), further
        # signals would only cut that short: ignored (signal handlers belong to the main thread).
        ignored = (signal.SIGINT, signal.SIGTERM) if threading.current_thread() is threading.main_thread() else ()
        previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in ignored}
        try:
            log("stopping: the runs under way save a checkpoint (rerun the same command to resume them)")
            # A run reads the flag before every step, so it stops between two steps; the signal is
            # for one that has not stopped within the grace period (in an evaluation, a compile):
            # sent at once, it would mostly land inside a step and checkpoint half of it.
            wait(futures, timeout=STOP_GRACE_S)
            for child in multiprocessing.active_children():  # a SIGTERM reached only this process
                with suppress(ProcessLookupError):  # it exited meanwhile
                    os.kill(child.pid, signal.SIGINT)
            pool.shutdown(wait=True, cancel_futures=True)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        raise
    pool.shutdown(wait=True)
