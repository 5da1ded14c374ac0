"""What a study costs on this machine: each spec's steps/s in a short timed stretch, and its runs' hours.

    python benchmarks/bench_study_cost.py                      # the specs of issue 14's blocks
    python benchmarks/bench_study_cost.py --steps 300000 specs/walker2d_5p.yaml

Each spec runs as `bsn compare` runs it: one torch thread (a 2-core machine runs two workers),
float32, `compile: auto` for a run of --steps; after the random warm-up and the first update (the
compilation, timed), --timed steps are timed. A run's hours = warm-up + first update + the rest at
the timed rate (evaluations add ~1-3%: 10 episodes every 5,000 steps). SB3 SAC is timed the same way.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

import bsn
from bsn.training.trainer import Trainer, resolve_runtime

SPECS = Path(__file__).resolve().parent.parent / "specs"
# (spec, trunk override) of issue 14's blocks: Walker2d, the Hopper ablations, Humanoid
DEFAULT = [
    ("walker2d_1p", None),
    ("walker2d_5p", None),
    ("hopper_1p", None),
    ("hopper_3p", None),
    ("ablations/hopper_3p_paper", None),
    ("humanoid_1p", None),
    ("humanoid_5p", "shared"),
    ("humanoid_9p", "shared"),
    ("humanoid_5p", None),
]


def time_bsn(path: Path, run_steps: int, timed: int, tmp: Path, trunk: str | None) -> tuple[str, float, float]:
    spec = bsn.load_spec(path)
    never = 10**9
    spec = bsn.spec.apply_overrides(
        spec, {"precision": "float32", "eval_every": never, "checkpoint_every": never, "log_every": never}
    )
    name = spec.name
    if trunk:
        spec.policy.trunk, name = trunk, f"{name} (trunk {trunk})"
    runtime = resolve_runtime(spec.train, run_steps, 0, threads=1, log=lambda *_: None)
    trainer = Trainer(spec, tmp / name.replace(" ", "_"), 0, run_steps, progress=False, runtime=runtime)
    warm = max(spec.train.learning_starts, spec.train.batch_size)
    start = time.perf_counter()
    trainer.advance(warm)  # random steps and the first update (the compilation, when compiled)
    fixed = time.perf_counter() - start
    trainer.advance(50)
    start = time.perf_counter()
    trainer.advance(timed)
    rate = timed / (time.perf_counter() - start)
    mode = "compiled" if trainer.runtime.compile else "eager"
    return f"{name}, {mode}", rate, (fixed + (run_steps - warm) / rate) / 3600


def time_sb3(env_id: str, run_steps: int, timed: int) -> tuple[str, float, float]:
    import gymnasium as gym
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", gym.make(env_id), learning_starts=10_000, seed=0, device="cpu")  # zoo's warm-up
    start = time.perf_counter()
    model.learn(10_050)
    fixed = time.perf_counter() - start
    start = time.perf_counter()
    model.learn(timed, reset_num_timesteps=False)
    rate = timed / (time.perf_counter() - start)
    return f"SB3 SAC {env_id}", rate, (fixed + (run_steps - 10_050) / rate) / 3600


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("specs", nargs="*", help="spec files (default: issue 14's)")
    parser.add_argument("--steps", type=int, default=300_000, help="the run length to cost")
    parser.add_argument("--timed", type=int, default=1_000, help="timed steps per spec")
    parser.add_argument("--shared", action="store_true", help="also time each multi-tactic spec with trunk: shared")
    parser.add_argument("--sb3", nargs="*", default=["Walker2d-v5", "Humanoid-v5"], help="envs to time SB3 SAC on")
    args = parser.parse_args()
    torch.set_num_threads(1)
    from bsn import machine

    print(f"CPU: {machine.cpu_model()} ({machine.cpu_capability()}), 1 thread, runs of {args.steps:,} steps")
    jobs = [(Path(p), None) for p in args.specs] or [(SPECS / f"{name}.yaml", trunk) for name, trunk in DEFAULT]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path, trunk in jobs:
            rows.append(time_bsn(path, args.steps, args.timed, Path(tmp), trunk))
            if args.shared and trunk is None and len(bsn.load_spec(path).tactics) > 1:
                rows.append(time_bsn(path, args.steps, args.timed, Path(tmp), "shared"))
            print(f"  {rows[-1][0]}: {rows[-1][1]:.0f} steps/s", flush=True)
    for env_id in args.sb3:
        rows.append(time_sb3(env_id, args.steps, args.timed))
    print(f"\n| spec (1 thread, float32) | steps/s | hours per {args.steps:,}-step run |")
    print("|---|---:|---:|")
    for name, rate, hours in rows:
        print(f"| {name} | {rate:.0f} | {hours:.2f} |")


if __name__ == "__main__":
    main()
