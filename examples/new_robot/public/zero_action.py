"""What a walk spec's robot does with no policy: zero action (every servo at its set point; with
`gait: trot`, the generator alone) for deterministic episodes, as the evaluations run them.

    .venv/bin/python examples/new_robot/public/zero_action.py SPEC [--episodes 3] [--seed 0] [--uniform | --noise SIGMA]

Prints each episode's return, steps and forward distance: the reference a trained policy's
evaluations (evaluations.csv's `forward` column) are measured against. The episodes are the ones a
run of seed SEED evaluates on (the same reset seeds). With --uniform, actions drawn uniformly from the
action space instead, as train.random_steps' warm-up draws them: what the warm-up's data looks like.
With --noise SIGMA, Gaussian actions of standard deviation SIGMA in the action space's [-1, 1] units
(clipped into it): about what a young policy's exploration does (a squashed Gaussian with std 0.2 at
action_scale 0.1 moves the set points by about +-0.02 rad): how robust the standing or gait is.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bsn import load_spec
from bsn.training.envs import make_training_env
from bsn.training.evaluation import EVAL_SEED_OFFSET, evaluate_episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("spec", type=Path)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    kind = parser.add_mutually_exclusive_group()
    kind.add_argument("--uniform", action="store_true", help="uniform-random actions (the warm-up's)")
    kind.add_argument("--noise", type=float, default=0.0, help="Gaussian actions of this std, in [-1, 1] units")
    args = parser.parse_args()
    if not args.noise >= 0:  # also refuses nan
        parser.error("--noise must be a number >= 0")
    spec = load_spec(args.spec)
    env = make_training_env(spec)
    middle = ((env.action_space.low + env.action_space.high) / 2).astype(env.action_space.dtype)
    half_width = ((env.action_space.high - env.action_space.low) / 2).astype(env.action_space.dtype)
    env.action_space.seed(args.seed)
    rng = np.random.default_rng(args.seed)
    steps = []

    def zero(obs):
        steps[-1] += 1
        if args.uniform:
            return env.action_space.sample()
        if args.noise:
            unit = np.clip(rng.normal(0.0, args.noise, size=middle.shape), -1.0, 1.0)
            return (middle + half_width * unit).astype(env.action_space.dtype)
        return middle

    returns, forward = [], []
    for k in range(args.episodes):  # one at a time, to count each episode's steps
        steps.append(0)
        done = evaluate_episodes(zero, env, 1, args.seed + EVAL_SEED_OFFSET + k)  # a run of --seed's episodes
        returns += done.returns
        forward += done.forward or [float("nan")]
        print(f"episode {k}: return {returns[-1]:.1f}, {steps[-1]} steps, forward {forward[-1]:.2f} m")
    what = "uniform-random" if args.uniform else f"Gaussian (std {args.noise:g})" if args.noise else "zero"
    print(
        f"{spec.name}, {what} action: return {np.mean(returns):.1f}, steps {np.mean(steps):.0f}, forward "
        f"{np.mean(forward):.2f} m (min {np.min(forward):.2f}, max {np.max(forward):.2f}) over {args.episodes} episodes"
    )


if __name__ == "__main__":
    main()
