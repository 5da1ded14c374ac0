"""Where a sweep's jobs run: in this process, on a pool of worker processes, or as Ray tasks."""

from __future__ import annotations

import os
import threading
from contextlib import suppress

from bsn.study.job_runner import run_job
from bsn.study.jobs import Job
from bsn.study.stopping import STOP_GRACE_S, ctrl_c_held, worker_init


def run_jobs(jobs: list[Job], workers: int, use_ray: bool, ray_address: str | None, threads: int, log) -> list[dict]:
    """The jobs' outcomes: as Ray tasks, in this process one after the other (`workers` 1), or on a
    pool of `workers` processes. A stop (KeyboardInterrupt) goes on up once the runs have saved."""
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
            log(_line(outcomes, jobs))
    elif workers <= 1:
        for job in jobs:
            outcomes.append(run_job(job))
            log(_line(outcomes, jobs))
            if outcomes[-1]["status"] == "interrupted":  # the trainer caught a Ctrl-C: stop the sweep
                raise KeyboardInterrupt
    else:
        _run_in_pool(jobs, workers, outcomes, log)
    return outcomes


def _line(outcomes: list[dict], jobs: list[Job]) -> str:
    """'[k/n] KEY: STATUS', and what the job said beside it (e.g. where an earlier spec's run was moved)."""
    last = outcomes[-1]
    note = f" ({last['note']})" if last.get("note") else ""
    return f"[{len(outcomes)}/{len(jobs)}] {last['key']}: {last['status']}{note}"


def _run_in_pool(jobs: list[Job], workers: int, outcomes: list[dict], log) -> None:
    """The jobs on `workers` processes. On a Ctrl-C or SIGTERM (KeyboardInterrupt here) the jobs not
    begun are cancelled, the runs under way are interrupted, save their checkpoints and are marked
    interrupted, and KeyboardInterrupt goes on up once they have."""
    import multiprocessing
    import signal
    from concurrent.futures import ProcessPoolExecutor, as_completed, wait

    context = multiprocessing.get_context("spawn")
    stop_flag = context.RawValue("b", 0)
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=worker_init, initargs=(stop_flag,))
    futures = []
    try:
        with ctrl_c_held():  # the pool starts its workers (and its manager thread) as jobs are submitted
            futures = [pool.submit(run_job, job) for job in jobs]
        for future in as_completed(futures):
            outcomes.append(future.result())
            log(_line(outcomes, jobs))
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
