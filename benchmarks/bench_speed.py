"""Training speed of bsn against Stable-Baselines3 SAC, measured in one run.

    python benchmarks/bench_speed.py                 # the README table (a few minutes)
    python benchmarks/bench_speed.py --steps 500     # quicker, noisier

Part 1: environment steps per second on Hopper-v5 after warm-up, one gradient update
per step, batch 256, 256x256 networks, for bsn SAC (hopper_1p), bsn BSAC (hopper_3p)
and SB3 SAC, with the same number of torch threads; prints the ratios to SB3.
Each bsn row is repeated with `train.precision: bfloat16`.
Part 2: time of one update for walker2d_5p (separate and shared trunks) against
walker2d_1p, beside the ratio of their floating-point operations (counted by
torch.utils.flop_counter on the same update).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

import bsn
from bsn.agent import BSACAgent
from bsn.buffer import ReplayBuffer
from bsn.trainer import Trainer

SPECS = Path(__file__).resolve().parent.parent / "specs"
WARMUP = 1_000  # random steps that fill the buffer before updates start


def bsn_steps_per_second(spec_name: str, steps: int, tmp: Path, precision: str = "float32") -> float:
    spec = bsn.load_spec(SPECS / f"{spec_name}.yaml")
    spec = bsn.trainer.apply_overrides(
        spec,
        {
            "random_steps": WARMUP,
            "learning_starts": WARMUP,
            "total_steps": WARMUP + steps,
            "eval_every": 10**9,
            "checkpoint_every": 10**9,
            "log_every": 10**9,
            "precision": precision,
        },
    )
    trainer = Trainer(
        spec, tmp / f"{spec_name}_{precision}", seed=0, total_steps=WARMUP + steps, threads=None, progress=False
    )
    for _ in range(WARMUP + 20):  # warm-up, plus a few updates so allocators settle
        trainer._env_step()
        trainer._learn()
    start, done = time.perf_counter(), trainer.step
    while trainer.step < WARMUP + steps:
        trainer._env_step()
        trainer._learn()
    return (trainer.step - done) / (time.perf_counter() - start)


def sb3_steps_per_second(steps: int) -> float:
    import gymnasium as gym
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    class Clock(BaseCallback):
        def __init__(self):
            super().__init__()
            self.t0 = self.n0 = None

        def _on_step(self) -> bool:
            if self.num_timesteps == WARMUP + 20:
                self.t0, self.n0 = time.perf_counter(), self.num_timesteps
            return True

    clock = Clock()
    model = SAC(
        "MlpPolicy",
        gym.make("Hopper-v5"),
        learning_starts=WARMUP,
        batch_size=256,
        train_freq=1,
        gradient_steps=1,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [256, 256]},
    )
    model.learn(WARMUP + 20 + steps, callback=clock)
    return (model.num_timesteps - clock.n0) / (time.perf_counter() - clock.t0)


def update_cost(spec_name: str, trunk: str, iters: int, precision: str = "float32") -> tuple[float, float]:
    """(seconds per update, FLOPs per update) for a spec on synthetic data."""
    from torch.utils.flop_counter import FlopCounterMode

    spec = bsn.load_spec(SPECS / f"{spec_name}.yaml")
    spec.policy.trunk = trunk
    spec.train.precision = precision
    graph = bsn.resolve(spec)
    obs_dim = 17
    torch.manual_seed(0)
    agent = BSACAgent(graph, obs_dim, spec.policy, spec.train)
    buffer = ReplayBuffer(4096, obs_dim, graph.action_dim)
    for _ in range(4096):
        buffer.add(
            np.random.randn(obs_dim), np.random.uniform(-1, 1, graph.action_dim), 1.0, np.random.randn(obs_dim), False
        )
    batches = [buffer.sample(256) for _ in range(iters)]
    for b in batches[:10]:
        agent.update(b)
    counter = FlopCounterMode(display=False)
    with counter:
        agent.update(batches[0])
    start = time.perf_counter()
    for b in batches:
        agent.update(b)
    return (time.perf_counter() - start) / iters, float(counter.get_total_flops())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1500, help="timed environment steps per configuration")
    parser.add_argument("--updates", type=int, default=300, help="timed updates per configuration in part 2")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    import tempfile

    print(f"torch {torch.__version__}, {args.threads} threads, {args.steps} timed steps after {WARMUP} warm-up")
    with tempfile.TemporaryDirectory() as tmp:
        sb3 = sb3_steps_per_second(args.steps)
        rows = [("SB3 SAC", sb3)]
        for name in ("hopper_1p", "hopper_3p"):
            rows.append((f"bsn {name}", bsn_steps_per_second(name, args.steps, Path(tmp))))
            rows.append((f"bsn {name}, bf16 matmuls", bsn_steps_per_second(name, args.steps, Path(tmp), "bfloat16")))
    print("\n| Hopper-v5, UTD 1, batch 256, 256x256 | steps/s | vs SB3 SAC |")
    print("|---|---:|---:|")
    for name, rate in rows:
        print(f"| {name} | {rate:.0f} | {rate / sb3:.2f}x |")

    print("\n| update cost (walker2d, batch 256) | ms/update | time vs 1P | FLOPs vs 1P | time ratio / FLOP ratio |")
    print("|---|---:|---:|---:|---:|")
    base_t, base_f = update_cost("walker2d_1p", "separate", args.updates)
    print(f"| walker2d_1p | {base_t * 1e3:.2f} | 1.00x | 1.00x | 1.00 |")
    for trunk, precision in (("separate", "float32"), ("shared", "float32"), ("separate", "bfloat16")):
        t, f = update_cost("walker2d_5p", trunk, args.updates, precision)
        label = f"walker2d_5p {trunk} trunk" + (", bf16 matmuls" if precision == "bfloat16" else "")
        print(
            f"| {label} | {t * 1e3:.2f} | {t / base_t:.2f}x | {f / base_f:.2f}x | {(t / base_t) / (f / base_f):.2f} |"
        )


if __name__ == "__main__":
    main()
