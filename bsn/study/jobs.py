"""Planning a sweep: the algorithms of `--algos` and one `Job` per (algorithm, seed), each with the
hash that makes two runs of a label the same run wherever they ran."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from bsn.errors import BsnError
from bsn.study.baselines import CHECKPOINT_EVERY

SB3_ALGOS = ("sac", "td3", "ddpg", "ppo", "crossq")


class CompareError(BsnError, ValueError):
    """A sweep that cannot be planned or run: a bad --algos, a spec of another env, a locked workspace."""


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


@dataclass(frozen=True)
class Job:
    """One (algorithm, seed) run of a sweep, as a worker process or a Ray task receives it (picklable)."""

    env: str
    label: str
    spec_path: str | None  # a bsn spec, or None for an SB3 baseline
    sb3: str | None  # the SB3 algorithm ("sac", ...), or None for a bsn spec
    seed: int
    steps: int
    eval_every: int
    eval_episodes: int
    spec_hash: str | None  # what makes two runs of a label the same run (see `plan`)
    workspace: str
    threads: int | None  # each run's torch threads, set by `compare` once it knows how many run at once
    sb3_checkpoint_every: int
    train_overrides: dict  # train fields every bsn run of the sweep shares (precision, device)
    run_dir: str

    @property
    def key(self) -> str:
        return run_key(self.env, self.label, self.seed, self.steps)

    def recorded(self) -> dict:
        """What results.db records as the run's config (threads: this segment's)."""
        names = ("env", "label", "spec_path", "sb3", "seed", "steps", "eval_every", "eval_episodes", "threads")
        return {name: getattr(self, name) for name in names}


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
) -> list[Job]:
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
                Job(
                    env=env,
                    label=algo.label,
                    spec_path=algo.spec_path,
                    sb3=algo.sb3,
                    seed=seed,
                    steps=steps,
                    eval_every=eval_every,
                    eval_episodes=eval_episodes,
                    spec_hash=hashes.get(algo.label),
                    workspace=str(workspace),
                    threads=threads,
                    sb3_checkpoint_every=sb3_checkpoint_every,
                    train_overrides=train_overrides,
                    run_dir=str(workspace / "runs" / env / algo.label / f"seed{seed}-{steps}"),
                )
            )
    return jobs
