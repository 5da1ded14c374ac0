"""Deterministic evaluation episodes on a separately seeded env: one code path for every algorithm."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

EVAL_SEED_OFFSET = 1_000_000  # evaluation episodes of seed s start at s + this: never a training seed


def evaluate(policy: Callable[[np.ndarray], np.ndarray], env, episodes: int, seed: int) -> list[float]:
    """Returns of `episodes` episodes; episode k is reset with seed `seed + k`.

    `policy` maps one observation to one env-unit action (deterministic for evaluation).
    """
    returns = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return returns
