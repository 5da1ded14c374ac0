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


def evaluation_record(step: int, returns: list[float]) -> dict:
    """One evaluation as every caller keeps it: {"step", "mean", "std", "returns"}."""
    return {"step": step, "mean": float(np.mean(returns)), "std": float(np.std(returns)), "returns": list(returns)}


def evaluation_row(record: dict) -> dict:
    """The record as a row of evaluations.csv (the same file for bsn and SB3 runs)."""
    return {
        "step": record["step"],
        "mean_return": record["mean"],
        "std_return": record["std"],
        "returns": " ".join(f"{r:.3f}" for r in record["returns"]),
    }
