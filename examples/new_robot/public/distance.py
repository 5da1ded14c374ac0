"""How far a trained walk policy goes: per deterministic episode, the return, the steps it stayed up
and the forward distance of the base (x at the end minus x at the start).

    .venv/bin/python examples/new_robot/public/distance.py RUN_DIR [--episodes 10] [--seed 0]

Episode k is reset with seed SEED + k, as `bsn eval` does. It replays a checkpoint with today's code;
runs trained since evaluations measured the distance have it for every evaluation already (the
`forward` column of evaluations.csv, exported by `bsn results export` as ENV_forward.csv).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from bsn.runs.inference import load_policy
from bsn.training.envs import make_training_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    loaded = load_policy(args.run_dir)
    net = loaded.deterministic
    env = make_training_env(loaded.spec)
    rows = []
    for k in range(args.episodes):
        obs, info = env.reset(seed=args.seed + k)
        start, total, steps, done = info["x_position"], 0.0, 0, False
        while not done:
            with torch.no_grad():
                action = net(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy()
            obs, reward, terminated, truncated, info = env.step(action)
            total, steps, done = total + float(reward), steps + 1, terminated or truncated
        rows.append((total, steps, info["x_position"] - start))
        print(f"episode {k}: return {total:.1f}, {steps} steps, forward {rows[-1][2]:.2f} m")
    returns, steps, distance = (np.array(c) for c in zip(*rows, strict=True))
    print(
        f"{loaded.spec.name} at step {loaded.step}: return {returns.mean():.1f}, steps {steps.mean():.0f}, "
        f"forward {distance.mean():.2f} m (min {distance.min():.2f}, max {distance.max():.2f}) over {args.episodes} episodes"
    )


if __name__ == "__main__":
    main()
