"""Deterministic evaluation episodes on a separately seeded env: one code path for every algorithm."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

EVAL_SEED_OFFSET = 1_000_000  # evaluation episodes of seed s start at s + this: never a training seed


class Episodes(NamedTuple):
    """What evaluation episodes measured: each one's return and, where the env reports the base's
    `x_position` in its info (Gymnasium's locomotion envs, bsn's walk), its forward distance."""

    returns: list[float]
    forward: list[float] | None  # metres: x at the episode's end minus x at its reset; None if not reported


def evaluate_episodes(policy: Callable[[np.ndarray], np.ndarray], env, episodes: int, seed: int) -> Episodes:
    """Run `episodes` episodes; episode k is reset with seed `seed + k`.

    `policy` maps one observation to one env-unit action (deterministic for evaluation).
    """
    returns, forward = [], []
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        start = info.get("x_position")
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
        if start is not None and "x_position" in info:
            forward.append(float(info["x_position"]) - float(start))
    return Episodes(returns, forward if len(forward) == episodes else None)


def evaluate(policy: Callable[[np.ndarray], np.ndarray], env, episodes: int, seed: int) -> list[float]:
    """Returns of `episodes` episodes; episode k is reset with seed `seed + k`."""
    return evaluate_episodes(policy, env, episodes, seed).returns


def evaluation_record(step: int, returns: list[float], forward: list[float] | None = None) -> dict:
    """One evaluation as every caller keeps it: {"step", "mean", "std", "returns"}, and "forward" (each
    episode's forward distance in metres) where it was measured."""
    record = {"step": step, "mean": float(np.mean(returns)), "std": float(np.std(returns)), "returns": list(returns)}
    if forward is not None:
        record["forward"] = list(forward)
    return record


def evaluation_row(record: dict) -> dict:
    """The record as a row of evaluations.csv (the same file for bsn and SB3 runs)."""
    return {
        "step": record["step"],
        "mean_return": record["mean"],
        "std_return": record["std"],
        "returns": " ".join(f"{r:.3f}" for r in record["returns"]),
        **({"forward": " ".join(f"{x:.3f}" for x in record["forward"])} if "forward" in record else {}),
    }
