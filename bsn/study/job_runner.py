"""Running one job of a sweep: a bsn spec (train, or resume exactly from its checkpoint) or an SB3
baseline, every evaluation recorded in the workspace's results.db as it happens."""

from __future__ import annotations

import json
import time
from pathlib import Path

from bsn.machine import cpu_model
from bsn.storage.run_dir import RunDir, package_versions
from bsn.study.evaluations import SEGMENT_SEPARATORS
from bsn.study.jobs import Job
from bsn.study.results import ResultsDB
from bsn.study.stopping import running_job, stop_asked
from bsn.training.evaluation import EVAL_SEED_OFFSET


def run_job(job: Job) -> dict:
    """Run (or skip, or resume) one job; safe in a worker process or a Ray task."""
    if stop_asked():
        return {"key": job.key, "status": "not started"}
    with running_job():
        return _run_job(job)


def _run_job(job: Job) -> dict:
    import torch

    torch.set_num_threads(job.threads)
    db = ResultsDB(Path(job.workspace) / "results.db")
    key = job.key
    existing = db.run(key)
    changed = existing is not None and existing["spec_hash"] != job.spec_hash
    if existing is not None and existing["status"] == "finished":
        if changed:
            return {
                "key": key,
                "status": "failed",
                "message": f"the spec {job.spec_path} changed since this run finished (spec hash "
                f"{existing['spec_hash']} -> {job.spec_hash}): give it a new label, or remove {job.run_dir} "
                "and its row to run it again",
            }
        return {"key": key, "status": "skipped"}
    config = job.recorded()  # threads: this segment's (a resumed bsn run keeps its recorded count)
    versions = package_versions() | {"cpu": cpu_model()}
    if existing is not None and not changed and _resumable(job):
        versions = _with_earlier_segments(versions, json.loads(existing["versions"] or "{}"))
    run_id = db.upsert_run(
        key,
        env=job.env,
        algo=job.label,
        seed=job.seed,
        steps=job.steps,
        config=config,
        versions=versions,
        status="running",
        spec_hash=job.spec_hash,
        run_dir=job.run_dir,
    )
    clock = _Clock()

    def record(evaluation: dict) -> None:
        db.add_eval(run_id, evaluation["step"], evaluation["returns"])
        # the time so far, at every evaluation: a run killed with its machine keeps all but the last bit
        db.set_status(run_id, "running", wall_s=clock.lap())

    run_dir = Path(job.run_dir)
    note = ""
    if changed and run_dir.exists():  # an unfinished run of another spec: start again, do not resume it,
        aside = _set_aside(run_dir, existing["spec_hash"])  # and keep its work (delete it by hand when done)
        note = f"its spec changed: the unfinished run of the earlier spec was moved to {aside}"
    if changed:
        db.clear_evals_after(run_id, -1)
    try:
        if job.sb3 is None:
            status = _run_bsn(job, run_dir, lambda step: db.clear_evals_after(run_id, step), record)
        else:
            status = _run_sb3(job, run_dir, lambda step: db.clear_evals_after(run_id, step), record)
    except KeyboardInterrupt:
        db.set_status(run_id, "interrupted", wall_s=clock.lap())
        raise
    except Exception as exc:  # one failed run must not stop the sweep
        db.set_status(run_id, "failed", wall_s=clock.lap(), message=f"{type(exc).__name__}: {exc}")
        return {"key": key, "status": "failed", "message": str(exc)}
    db.set_status(run_id, status, wall_s=clock.lap())
    return {"key": key, "status": status, **({"note": note} if note else {})}


def _set_aside(run_dir: Path, old_hash: str) -> Path:
    """Move an unfinished run of an earlier spec out of the new run's way, beside it, named by its spec hash."""
    aside = run_dir.with_name(f"{run_dir.name}.spec-{old_hash or 'none'}")
    n = 1
    while aside.exists():
        n += 1
        aside = run_dir.with_name(f"{run_dir.name}.spec-{old_hash or 'none'}-{n}")
    run_dir.rename(aside)
    return aside


def _run_bsn(job: Job, run_dir: Path, clear_evals_after, record) -> str:
    """Train the job's spec, or resume it exactly from its newest checkpoint; 'finished' or 'interrupted'.
    `clear_evals_after(step)` drops the recorded evaluations a resumed run will make again."""
    from bsn.training.trainer import resume, train

    if _resumable(job):  # the evaluations after the checkpoint are dropped only once resume can go on
        result = resume(
            run_dir,
            progress=False,
            log=lambda *_: None,
            on_eval=record,
            should_stop=stop_asked,
            on_resume=clear_evals_after,
        )
    else:
        if run_dir.exists():
            import shutil

            shutil.rmtree(run_dir)  # started but never checkpointed: start again
        result = train(
            job.spec_path,
            steps=job.steps,
            seed=job.seed,
            run_dir=run_dir,
            threads=job.threads,
            overrides={"eval_every": job.eval_every, "eval_episodes": job.eval_episodes, **job.train_overrides},
            progress=False,
            log=lambda *_: None,
            on_eval=record,
            should_stop=stop_asked,
        )
    return "finished" if result.status == "finished" else "interrupted"


def _run_sb3(job: Job, run_dir: Path, clear_evals_after, record) -> str:
    """Train the job's SB3 baseline, from its newest checkpoint if it has one (SB3's own format)."""
    from bsn.study.baselines import latest_checkpoint, train_sb3

    found = latest_checkpoint(run_dir)
    clear_evals_after(found[1] if found else -1)  # no checkpoint: start from scratch
    train_sb3(
        job.sb3,
        job.env,
        job.seed,
        job.steps,
        run_dir,
        job.eval_every,
        job.eval_episodes,
        job.seed + EVAL_SEED_OFFSET,
        on_eval=record,
        checkpoint_every=job.sb3_checkpoint_every,
        resume_from=found,
        should_stop=stop_asked,
    )
    return "finished"


def _resumable(job: Job) -> bool:
    """Does the job's run directory hold a checkpoint to go on from?"""
    if job.sb3 is None:
        files = RunDir(job.run_dir)
        return files.exists() and bool(files.checkpoints())
    from bsn.study.baselines import latest_checkpoint

    return latest_checkpoint(Path(job.run_dir)) is not None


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
