"""Stable-Baselines3 reference algorithms with rl-baselines3-zoo's MuJoCo hyperparameters,
evaluated by bsn's own evaluation code (same protocol as bsn runs)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bsn.evaluation import evaluate
from bsn.run_dir import EVALUATIONS, CsvLog

# rl-baselines3-zoo hyperparams/*.yml, MuJoCo entries (Hopper/Walker2d/Humanoid share them;
# PPO's are its tuned Hopper values). Anything not listed is the SB3 default.
ZOO: dict[str, dict] = {
    "sac": {"learning_starts": 10_000},
    "td3": {"learning_starts": 10_000, "action_noise_std": 0.1},
    "ddpg": {"learning_starts": 10_000, "action_noise_std": 0.1},
    "ppo": {
        "normalize": True,
        "n_steps": 512,
        "batch_size": 32,
        "gamma": 0.999,
        "learning_rate": 9.80828e-05,
        "ent_coef": 0.00229519,
        "clip_range": 0.2,
        "n_epochs": 5,
        "gae_lambda": 0.99,
        "max_grad_norm": 0.7,
        "vf_coef": 0.835671,
        "policy_kwargs": {
            "log_std_init": -2,
            "ortho_init": False,
            "activation_fn": "relu",
            "net_arch": {"pi": [256, 256], "vf": [256, 256]},
        },
    },
}


def make_model(algo: str, env_id: str, seed: int, hyperparams: dict | None = None):
    """An SB3 model on a fresh env; returns (model, normaliser or None)."""
    import gymnasium as gym
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    params = dict(ZOO[algo] if hyperparams is None else hyperparams)
    normalize = params.pop("normalize", False)
    noise_std = params.pop("action_noise_std", None)
    policy_kwargs = dict(params.pop("policy_kwargs", {}))
    if isinstance(policy_kwargs.get("activation_fn"), str):
        policy_kwargs["activation_fn"] = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh}[policy_kwargs["activation_fn"]]
    env = DummyVecEnv([lambda: gym.make(env_id)])
    env.seed(seed)
    norm = None
    if normalize:
        env = norm = VecNormalize(env, gamma=params.get("gamma", 0.99))
    if noise_std is not None:
        n = env.action_space.shape[0]
        params["action_noise"] = NormalActionNoise(np.zeros(n), noise_std * np.ones(n))
    cls = {"sac": sb3.SAC, "td3": sb3.TD3, "ddpg": sb3.DDPG, "ppo": sb3.PPO}[algo]
    model = cls("MlpPolicy", env, seed=seed, device="cpu", policy_kwargs=policy_kwargs or None, verbose=0, **params)
    return model, norm


def train_sb3(
    algo: str,
    env_id: str,
    seed: int,
    steps: int,
    run_dir: Path,
    eval_every: int,
    eval_episodes: int,
    eval_seed: int,
    on_eval: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Train one SB3 baseline; evaluate it every `eval_every` steps with bsn.evaluation.evaluate."""
    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback

    run_dir.mkdir(parents=True, exist_ok=True)
    model, norm = make_model(algo, env_id, seed)
    eval_env = gym.make(env_id)
    log = CsvLog(run_dir / EVALUATIONS)
    records: list[dict] = []

    def policy(obs: np.ndarray) -> np.ndarray:
        if norm is not None:  # frozen running statistics, as at training time
            obs = norm.normalize_obs(obs)
        return model.predict(obs, deterministic=True)[0]

    def run_eval(step: int) -> None:
        returns = evaluate(policy, eval_env, eval_episodes, eval_seed)
        record = {"step": step, "mean": float(np.mean(returns)), "std": float(np.std(returns)), "returns": returns}
        records.append(record)
        log.write(
            {
                "step": step,
                "mean_return": record["mean"],
                "std_return": record["std"],
                "returns": " ".join(f"{r:.3f}" for r in returns),
            }
        )
        if on_eval is not None:
            on_eval(record)

    class EvalEvery(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0 or self.num_timesteps == steps:
                run_eval(self.num_timesteps)
            return self.num_timesteps < steps  # PPO would otherwise finish its rollout past the budget

    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=EvalEvery())
    if not records or records[-1]["step"] != model.num_timesteps:
        run_eval(model.num_timesteps)
    eval_env.close()
    (run_dir / "wall_s.txt").write_text(f"{time.perf_counter() - start:.1f}\n")
    return records
