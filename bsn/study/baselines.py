"""Stable-Baselines3 reference algorithms with rl-baselines3-zoo's MuJoCo hyperparameters,
evaluated by bsn's own evaluation code (same protocol as bsn runs).

Runs checkpoint every `checkpoint_every` steps (at an evaluation), where they are stopped
(Ctrl-C, or `should_stop`) and at the end (without the replay buffer) into RUN/sb3_checkpoint/:
SB3's own model zip, the replay buffer (off-policy algorithms; a reloaded SAC without it
relearns from nothing) and the VecNormalize statistics (PPO). An interrupted run resumes
from there. SB3 saves neither its RNG states nor the env's, so a resumed run continues
the same training but not bit for bit, and the episode under way is restarted. These
files are SB3's cloudpickle format: load only workspaces you wrote.
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bsn.spec.models import CROSSQ_CRITIC_WIDTH
from bsn.storage.run_dir import EVALUATIONS, CsvLog
from bsn.training.evaluation import evaluate, evaluation_record, evaluation_row

# rl-baselines3-zoo hyperparams/*.yml, MuJoCo entries (Hopper/Walker2d/Humanoid share them;
# PPO's are its tuned Hopper values). Anything not listed is the SB3 default. CrossQ (sb3-contrib):
# the zoo's learning_starts 5,000 and 256-wide actor, but critics of bsn's default CrossQ width instead
# of the zoo's 2,048, so that `sb3-crossq` against bsn's `crossq` compares implementations, not sizes
# (sb3-contrib's own defaults are what the zoo keeps: lr 1e-3, Adam betas (0.5, 0.999), policy
# delay 3, batch renorm in actor and critics, momentum 0.01, warm-up 100,000 steps).
ZOO: dict[str, dict] = {
    "sac": {"learning_starts": 10_000},
    "crossq": {
        "learning_starts": 5_000,
        "policy_kwargs": {"net_arch": {"pi": [256, 256], "qf": [CROSSQ_CRITIC_WIDTH, CROSSQ_CRITIC_WIDTH]}},
    },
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


CHECKPOINT = "sb3_checkpoint"
CHECKPOINT_EVERY = 20_000


def _sb3_class(algo: str):
    from bsn.extras import require

    require("stable_baselines3", purpose=f"the sb3-{algo} baseline")
    if algo == "crossq":
        require("sb3_contrib", purpose="the sb3-crossq baseline")
        from sb3_contrib import CrossQ

        return CrossQ
    import stable_baselines3 as sb3

    return {"sac": sb3.SAC, "td3": sb3.TD3, "ddpg": sb3.DDPG, "ppo": sb3.PPO}[algo]


def make_model(algo: str, env_id: str, seed: int, hyperparams: dict | None = None, resume_from: Path | None = None):
    """An SB3 model on a fresh env, or the one checkpointed in `resume_from`; returns (model, normaliser or None)."""
    import gymnasium as gym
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
    if resume_from is not None:
        if normalize:
            env = norm = VecNormalize.load(str(resume_from / "vecnormalize.pkl"), env)
        model = _sb3_class(algo).load(resume_from / "model.zip", env=env, device="cpu")
        if (resume_from / "replay_buffer.pkl").exists():
            model.load_replay_buffer(resume_from / "replay_buffer.pkl")
        return model, norm
    if normalize:
        env = norm = VecNormalize(env, gamma=params.get("gamma", 0.99))
    if noise_std is not None:
        n = env.action_space.shape[0]
        params["action_noise"] = NormalActionNoise(np.zeros(n), noise_std * np.ones(n))
    model = _sb3_class(algo)(
        "MlpPolicy", env, seed=seed, device="cpu", policy_kwargs=policy_kwargs or None, verbose=0, **params
    )
    return model, norm


def save_checkpoint(model, norm, run_dir: Path, step: int, with_buffer: bool = True) -> None:
    """Write RUN/sb3_checkpoint/ whole or not at all: fill a temporary folder, then swap it in.
    Whenever this is cut short, one complete checkpoint is left (the new one, or the one before it,
    possibly as .old). `with_buffer=False` leaves the replay buffer out (a finished run's)."""
    final, tmp, old = (run_dir / name for name in (CHECKPOINT, f"{CHECKPOINT}.tmp", f"{CHECKPOINT}.old"))
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    model.save(tmp / "model.zip")
    if with_buffer and getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(tmp / "replay_buffer.pkl")
    if norm is not None:
        norm.save(str(tmp / "vecnormalize.pkl"))
    (tmp / "step.txt").write_text(f"{step}\n")  # written last: marks the folder complete
    if final.exists():  # else .old is the newest complete one (an earlier swap was cut short): keep it
        shutil.rmtree(old, ignore_errors=True)
        os.replace(final, old)
    os.replace(tmp, final)
    shutil.rmtree(old, ignore_errors=True)


def latest_checkpoint(run_dir: Path) -> tuple[Path, int] | None:
    """(folder, step) of the newest complete checkpoint, if any (the .old one if a swap was cut short)."""
    for name in (CHECKPOINT, f"{CHECKPOINT}.old"):
        marker = run_dir / name / "step.txt"
        if marker.exists():
            return marker.parent, int(marker.read_text())
    return None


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
    checkpoint_every: int = CHECKPOINT_EVERY,
    resume_from: tuple[Path, int] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> list[dict]:
    """Train one SB3 baseline; evaluate it every `eval_every` steps with bsn.training.evaluation.evaluate.

    `resume_from` (the `latest_checkpoint` of the run) continues from that checkpoint, dropping the
    evaluations logged after it (the caller drops them from its store); None starts afresh.
    A KeyboardInterrupt, or `should_stop()` (asked every step) returning True, saves a checkpoint at
    the step reached and raises KeyboardInterrupt.
    """
    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback

    run_dir.mkdir(parents=True, exist_ok=True)
    found = resume_from
    if found is None:  # a fresh start: nothing of an earlier attempt may leak into this one
        (run_dir / EVALUATIONS).unlink(missing_ok=True)
        for name in (CHECKPOINT, f"{CHECKPOINT}.old"):
            shutil.rmtree(run_dir / name, ignore_errors=True)
    log = CsvLog(run_dir / EVALUATIONS)
    if found is not None:
        log.truncate_after(found[1])
    model, norm = make_model(algo, env_id, seed, resume_from=found[0] if found else None)
    last_saved = found[1] if found else 0
    eval_env = gym.make(env_id)
    records: list[dict] = []

    def policy(obs: np.ndarray) -> np.ndarray:
        if norm is not None:  # frozen running statistics, as at training time
            obs = norm.normalize_obs(obs)
        return model.predict(obs, deterministic=True)[0]

    def run_eval(step: int) -> None:
        returns = evaluate(policy, eval_env, eval_episodes, eval_seed)
        record = evaluation_record(step, returns)
        records.append(record)
        if on_eval is not None:  # first: a row in the CSV, which a resume goes by, means the caller has it too
            on_eval(record)
        log.write(evaluation_row(record))

    stop_asked = False

    class EvalEvery(BaseCallback):
        def _on_step(self) -> bool:
            nonlocal last_saved, stop_asked
            if should_stop is not None and should_stop():
                stop_asked = True
                return False
            if self.num_timesteps % eval_every == 0 or self.num_timesteps == steps:
                run_eval(self.num_timesteps)
                if self.num_timesteps - last_saved >= checkpoint_every and self.num_timesteps < steps:
                    save_checkpoint(model, norm, run_dir, self.num_timesteps)
                    last_saved = self.num_timesteps
            return self.num_timesteps < steps  # PPO would otherwise finish its rollout past the budget

    start = time.perf_counter()
    if found is not None and 0 < found[1] < steps and found[1] % eval_every == 0 and log.last_step() != found[1]:
        run_eval(found[1])  # stopped during this evaluation: the model checkpointed is the one it was for
    try:
        # learn() counts on from a loaded model's num_timesteps when not told to reset it.
        model.learn(
            total_timesteps=steps - model.num_timesteps, callback=EvalEvery(), reset_num_timesteps=found is None
        )
        if stop_asked:
            raise KeyboardInterrupt
        if log.last_step() != model.num_timesteps:
            run_eval(model.num_timesteps)
        # A finished run keeps its final model but not the replay buffer (~100 MB): stopped from
        # here on, it resumes as finished instead of training again from the last checkpoint.
        save_checkpoint(model, norm, run_dir, model.num_timesteps, with_buffer=False)
        last_saved = model.num_timesteps
    except KeyboardInterrupt:
        # A Ctrl-C may land mid-update: the checkpoint is then of a model a part of one update
        # along, which a resumed run (not bit for bit anyway, see above) trains on from.
        if model.num_timesteps > last_saved:
            save_checkpoint(model, norm, run_dir, model.num_timesteps)
        raise
    finally:
        eval_env.close()
    (run_dir / "wall_s.txt").write_text(f"{time.perf_counter() - start:.1f}\n")
    return records
