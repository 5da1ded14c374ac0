"""The BSAC training loop: spec -> graph -> agent -> run directory.

`train(spec, steps=..., seed=...)` and `resume(run_dir)` are the library entry
points; `bsn train` only calls them. One environment, explicit resets
(terminated and truncated handled separately), evaluation every `eval_every`
environment steps on a separately seeded env, atomic checkpoints that resume exactly.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

from bsn import machine
from bsn.errors import BsnError
from bsn.graph.resolve import resolve
from bsn.spec.models import Spec, load_spec
from bsn.spec.overrides import OverrideError, apply_overrides, parse_overrides
from bsn.storage import checkpoint
from bsn.storage.run_dir import CsvLog, RunDir, RunError
from bsn.training import envs
from bsn.training import runtime as runtimes
from bsn.training.agent import BSACAgent
from bsn.training.buffer import ReplayBuffer
from bsn.training.evaluation import EVAL_SEED_OFFSET, evaluate_episodes, evaluation_record, evaluation_row
from bsn.training.exploration import ColoredNoise
from bsn.training.progress import Progress
from bsn.training.signals import HeldSignals


class TrainingError(BsnError):
    """A run cannot start or continue (bad config, diverged, damaged checkpoint)."""


@dataclass
class TrainResult:
    run_dir: Path
    step: int
    status: Literal["finished", "interrupted"]
    evaluations: list[dict] = field(default_factory=list)  # {"step", "mean", "std", "returns"}

    @property
    def final_return(self) -> float | None:
        return self.evaluations[-1]["mean"] if self.evaluations else None


class Trainer:
    """One run's loop. `runtime` is resolved once, by `train` or `resume` (or `resolve_runtime`), which
    also own what the run's folder holds besides the logs and checkpoints the loop writes.
    `on_eval(record)` after every evaluation, `should_stop()` before every step: see `train`."""

    def __init__(
        self,
        spec: Spec,
        run_dir: Path,
        seed: int,
        total_steps: int,
        progress: bool,
        runtime: runtimes.Runtime,
        min_buffer_capacity: int = 0,
        on_eval: Callable[[dict], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ):
        self.spec, self.cfg = spec, spec.train
        self.run_dir, self.seed, self.total_steps = Path(run_dir), seed, total_steps
        self.progress = progress
        self.graph = resolve(spec)
        self.env = envs.make_training_env(spec)
        self.eval_env = envs.make_training_env(spec)
        obs_dim = self.env.observation_space.shape[0]
        if self.graph.action_dim != self.env.action_space.shape[0]:
            raise TrainingError("the spec's actuators do not match the env's action space")
        self.runtime = runtime
        self.device = self.runtime.torch_device
        torch.manual_seed(seed)
        self.agent = BSACAgent(self.graph, obs_dim, spec.policy, self.cfg, self.runtime)
        actor = self.agent.actor
        self._centre, self._half_range = actor.centre.cpu().numpy(), actor.half_range.cpu().numpy()
        # A resumed run keeps room for the transitions its checkpoint holds, whatever its new length.
        capacity = max(min(self.cfg.buffer_size, total_steps), min_buffer_capacity)
        self.buffer = ReplayBuffer(capacity, obs_dim, self.graph.action_dim, seed=seed, device=self.device)
        self.rng = np.random.default_rng(seed)  # random warm-up actions
        self.noise = None  # white exploration noise: the actor draws it
        if self.cfg.exploration_noise_beta > 0:
            length = self.env.spec.max_episode_steps if self.env.spec is not None else None
            beta, dims = self.cfg.exploration_noise_beta, self.graph.action_dim
            # its own stream, not another seed's warm-up generator (seed + 1 would be seed 1's)
            self.noise = ColoredNoise(beta, dims, length or 1000, np.random.SeedSequence([seed, NOISE_STREAM]))
        self.step = self.episodes = self.updates = 0
        self.wall_time = 0.0
        self.obs, _ = self.env.reset(seed=seed)
        self.episode_return, self.episode_length = 0.0, 0
        self.recent_returns: list[float] = []
        self.evaluations: list[dict] = []
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.files = RunDir(self.run_dir)
        self.ckpt_dir = self.files.checkpoint_dir
        self.metrics = CsvLog(self.files.metrics_file)
        self.eval_log = CsvLog(self.files.evaluations_file)
        self._tb = None
        self._tb_purge_step: int | None = None  # a resumed run drops the events logged after its checkpoint
        self.on_eval = on_eval  # e.g. bsn compare's results store
        # asked before every step; True stops the run as Ctrl-C does (a stop signal whose
        # KeyboardInterrupt landed somewhere that swallowed it, e.g. inside torch's compiler)
        self.should_stop = should_stop

    # -- the loop ----------------------------------------------------------------
    def run(self, log: Callable[[str], None] = print) -> TrainResult:
        status = "finished"
        started = time.perf_counter() - self.wall_time
        bar = Progress(self.total_steps, self.step, enabled=self.progress)
        compile_pending = self.runtime.compile  # say why the first update stalls
        try:
            # Ctrl-C and SIGTERM are held until the step under way is over (HeldSignals), so a stop's
            # checkpoint holds a state between two steps and the resumed run continues exactly.
            with bar, HeldSignals() as signals:
                if self._evaluation_missed():
                    self.eval_log.truncate_after(self.step - 1)  # a row the interrupted one wrote
                    self._evaluate()
                while self.step < self.total_steps:
                    signals.deliver()
                    if self.should_stop is not None and self.should_stop():
                        raise KeyboardInterrupt
                    self._env_step()
                    first_compiled = compile_pending and self._learning()  # (a resumed run may refill first)
                    if first_compiled:
                        log(
                            "compiling the update with torch.compile (once per run: seconds, up to ~40 s with a cold cache)"
                        )
                        compile_pending = False
                    metrics = self._learn()
                    if first_compiled and self.agent.compile_error:
                        log(
                            f"torch.compile failed ({self.agent.compile_error}); training goes on in eager mode, "
                            "same algorithm, slower (set train.compile=false to skip the attempt)"
                        )
                    step = self.step
                    self.wall_time = time.perf_counter() - started
                    if self._log_due():
                        self._log(metrics)
                    if self._evaluation_due():
                        self._evaluate()
                    if step % self.cfg.checkpoint_every == 0 and step < self.total_steps:
                        self.save_checkpoint()
                    bar.update(step, self.evaluations[-1]["mean"] if self.evaluations else None)
        except KeyboardInterrupt:
            status = "interrupted"
        try:
            if status == "interrupted":
                log(f"interrupted at step {self.step}; saving a checkpoint")
            self.save_checkpoint()
        except KeyboardInterrupt:  # a second stop landed in that save: it is redone, not lost
            log(f"stopped again while saving; saving the checkpoint at step {self.step} again")
            self.save_checkpoint()
        self._finish()
        return TrainResult(self.run_dir, self.step, status, list(self.evaluations))

    def advance(self, steps: int = 1) -> dict[str, float]:
        """Take `steps` environment steps, each followed by its gradient updates, without logging,
        evaluating or checkpointing (what `run` adds around each step). Returns the last step's
        metrics (empty unless that step is a logging step). The public stepping API, e.g. for
        benchmarks."""
        metrics: dict[str, float] = {}
        for _ in range(steps):
            self._env_step()
            metrics = self._learn()
        return metrics

    def _env_step(self) -> None:
        cfg = self.cfg
        if self.step < cfg.random_steps:
            action = self.rng.uniform(-1.0, 1.0, self.graph.action_dim).astype(np.float32)
        else:
            obs = torch.as_tensor(self.obs, dtype=torch.float32, device=self.device).unsqueeze(0)
            eps = None if self.noise is None else torch.as_tensor(self.noise.sample(), dtype=torch.float32)[None]
            action = self.agent.actor.act(obs, deterministic=False, noise=eps)[0].cpu().numpy()
        env_action = self._centre + self._half_range * action  # actor.to_env, in NumPy (once per step)
        next_obs, reward, terminated, truncated, _ = self.env.step(env_action)
        # Bootstrap through time-limit truncation (the state is not terminal) unless the preset says otherwise.
        done = terminated or (truncated and not cfg.bootstrap_on_truncation)
        self.buffer.add(self.obs, action, reward, next_obs, done)
        self.step += 1
        self.episode_return += float(reward)
        self.episode_length += 1
        if terminated or truncated:
            self.recent_returns.append(self.episode_return)
            self.episodes += 1
            self.episode_return, self.episode_length = 0.0, 0
            next_obs, _ = self.env.reset()
            if self.noise is not None:
                self.noise.reset()  # each episode its own noise sequences
        self.obs = next_obs

    def _learning(self) -> bool:
        """Does this step update the networks?"""
        return self.step >= self.cfg.learning_starts and len(self.buffer) >= self.cfg.batch_size

    def _learn(self) -> dict[str, float]:
        cfg = self.cfg
        if not self._learning():
            return {}
        metrics: dict[str, float] = {}
        for k in range(cfg.utd_ratio):
            want = self._log_due() and k == cfg.utd_ratio - 1
            check, metrics = self.agent.update(self.buffer.sample(cfg.batch_size), want_metrics=want)
            self.updates += 1
            if not torch.isfinite(check):
                raise TrainingError(
                    self._diverged(f"a loss became NaN or Inf at step {self.step} (update {self.updates})")
                )
        return metrics

    def _diverged(self, what: str) -> str:
        """The message of a run stopped by a non-finite loss: what it can come from, and what is kept."""
        saved = sorted(self.ckpt_dir.glob("ckpt_*.pt")) if self.ckpt_dir.is_dir() else []
        kept = f"the last checkpoint, {saved[-1]}, is intact" if saved else "no checkpoint had been saved yet"
        return (
            f"{what}; training stopped. It comes from the data or from a step too large: a reward or observation "
            "that is NaN, Inf or huge (the env's reward weights, a simulation that blew up), or learning rates "
            f"too high for these networks. {kept[0].upper() + kept[1:]}."
        )

    def _log(self, metrics: dict[str, float]) -> None:
        if metrics and not self.agent.parameters_finite():
            raise TrainingError(self._diverged(f"a network parameter became NaN or Inf at step {self.step}"))
        row = {
            "step": self.step,
            "episodes": self.episodes,
            "updates": self.updates,
            "charts/episode_return": float(np.mean(self.recent_returns)) if self.recent_returns else math.nan,
            **metrics,
            "time/wall_s": round(self.wall_time, 3),
            "time/steps_per_s": round(self.step / max(self.wall_time, 1e-9), 2),
        }
        self.recent_returns = []
        self.metrics.write(row, fields=self._metric_fields())
        tb = self._writer()
        for k, v in row.items():
            if k not in ("step",) and isinstance(v, (int, float)) and not (isinstance(v, float) and math.isnan(v)):
                tb.add_scalar(k, v, self.step)

    def _metric_fields(self) -> list[str]:
        if self.metrics.fields:
            return self.metrics.fields
        names = self.agent.metric_names()
        return ["step", "episodes", "updates", "charts/episode_return", *names, "time/wall_s", "time/steps_per_s"]

    def _log_due(self) -> bool:
        return self.step % self.cfg.log_every == 0 or self.step == self.total_steps

    def _evaluation_due(self) -> bool:
        return self.step % self.cfg.eval_every == 0 or self.step == self.total_steps

    def _evaluation_missed(self) -> bool:
        """A resumed run at an evaluation step without that step's evaluation: the stop landed in it
        (the checkpoint holds only evaluations recorded everywhere, see _evaluate)."""
        done = self.evaluations[-1]["step"] if self.evaluations else 0
        return 0 < self.step and self._evaluation_due() and done != self.step

    def _evaluate(self) -> None:
        actor = self.agent.actor

        def policy(obs: np.ndarray) -> np.ndarray:
            o = torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(0)
            return actor.to_env(actor.act(o, deterministic=True))[0].cpu().numpy()

        episodes = evaluate_episodes(policy, self.eval_env, self.cfg.eval_episodes, self.seed + EVAL_SEED_OFFSET)
        record = evaluation_record(self.step, episodes.returns, episodes.forward)
        # Kept last, once the results store and the CSV have it: a stop in between leaves the
        # evaluation out of the checkpoint, and the resumed run does it again (the same returns:
        # fixed episode seeds, a deterministic policy) instead of never.
        if self.on_eval is not None:
            self.on_eval(record)  # e.g. bsn compare's results store: it replaces a step's row
        row = evaluation_row(record)
        if self.eval_log.fields is not None and "forward" not in self.eval_log.fields:
            row.pop("forward", None)  # a run begun before evaluations measured the distance keeps its columns
        self.eval_log.write(row)
        self.evaluations.append(record)
        self._writer().add_scalar("eval/mean_return", record["mean"], self.step)
        if "forward" in record:
            self._writer().add_scalar("eval/mean_forward_m", float(np.mean(record["forward"])), self.step)

    def _writer(self):
        if self._tb is None:
            from torch.utils.tensorboard import SummaryWriter

            self._tb = SummaryWriter(str(self.files.tensorboard_dir), purge_step=self._tb_purge_step)
        return self._tb

    def _finish(self) -> None:
        if self._tb is not None:
            self._tb.close()
        self.env.close()
        self.eval_env.close()
        if self.evaluations:
            from bsn.storage.curve import plot_learning_curve

            plot_learning_curve(self.files.evaluations_file, self.files.curve_file, title=self.spec.name)

    # -- checkpoints ---------------------------------------------------------------
    def save_checkpoint(self) -> Path:
        state = {
            "format": 1,
            "step": self.step,
            "episodes": self.episodes,
            "updates": self.updates,
            "wall_time": self.wall_time,
            "agent": self.agent.training_state(),
            "buffer": self.buffer.state_dict(with_data=self.cfg.save_buffer),
            "torch_rng": torch.get_rng_state(),
            **({"cuda_rng": torch.cuda.get_rng_state()} if self.device.type == "cuda" else {}),
            "np_rng": self.rng.bit_generator.state,
            **({"exploration_noise": self.noise.state_dict()} if self.noise is not None else {}),
            "env": envs.snapshot(self.env),
            "obs": torch.as_tensor(self.obs),
            "episode": [self.episode_return, self.episode_length],
            "recent_returns": list(self.recent_returns),
            "evaluations": [dict(e) for e in self.evaluations],
        }
        path = checkpoint.save_atomic(state, checkpoint.path_for(self.ckpt_dir, self.step))
        checkpoint.prune(self.ckpt_dir)
        return path

    def load_checkpoint(self, state: dict) -> None:
        self._tb_purge_step = int(state["step"]) + 1  # what was logged at the checkpoint's step stays
        self.agent.load_training_state(state["agent"])
        self.buffer.load_state_dict(state["buffer"])
        torch.set_rng_state(state["torch_rng"])
        if self.device.type == "cuda" and "cuda_rng" in state:
            torch.cuda.set_rng_state(state["cuda_rng"])
        self.rng.bit_generator.state = state["np_rng"]
        if self.noise is not None and "exploration_noise" in state:
            self.noise.load_state_dict(state["exploration_noise"])
        self.step, self.episodes, self.updates = int(state["step"]), int(state["episodes"]), int(state["updates"])
        self.wall_time = float(state["wall_time"])
        exact = envs.restore(self.env, state["env"])
        if exact:
            self.obs = state["obs"].numpy()
            self.episode_return, self.episode_length = float(state["episode"][0]), int(state["episode"][1])
        else:  # no simulator state to restore: start a fresh episode
            self.obs, _ = self.env.reset()
            self.episode_return, self.episode_length = 0.0, 0
            if self.noise is not None:
                self.noise.reset()
        self.recent_returns = list(state["recent_returns"])
        self.evaluations = [dict(e) for e in state["evaluations"]]
        self.metrics.truncate_after(self.step)
        self.eval_log.truncate_after(self.step)


NOISE_STREAM = 1  # the colored exploration noise's generator: SeedSequence([seed, NOISE_STREAM])


def _default_run_dir(spec: Spec, seed: int) -> Path:
    return Path("runs") / spec.name / f"seed{seed}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


def train(
    spec: Spec | str | Path,
    *,
    steps: int | None = None,
    seed: int = 0,
    run_dir: str | Path | None = None,
    threads: int | None = None,
    eval_every: int | None = None,
    eval_episodes: int | None = None,
    checkpoint_every: int | None = None,
    overrides: dict[str, Any] | list[str] | None = None,
    device: str | None = None,
    progress: bool = True,
    log: Callable[[str], None] = print,
    on_eval: Callable[[dict], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> TrainResult:
    """Train a spec with BSAC and return the run. `spec` may be a Spec or a path to one.

    `on_eval(record)` is called after every evaluation with {"step", "mean", "std", "returns"} (a
    stop between it and the evaluations CSV makes the resumed run evaluate that step again and
    call it once more with the same record: keep records by step);
    `should_stop()` before every step: True interrupts the run (checkpoint, status "interrupted")."""
    spec_text = None
    if not isinstance(spec, Spec):
        spec_text = Path(spec).read_text()
        spec = load_spec(spec)
    elif spec._path is not None and spec._path.is_file():
        spec_text = spec._path.read_text()
    extra = {
        k: v
        for k, v in (
            ("eval_every", eval_every),
            ("eval_episodes", eval_episodes),
            ("checkpoint_every", checkpoint_every),
        )
        if v is not None
    }
    if steps is not None:
        extra["total_steps"] = steps
    if device is not None:
        extra["device"] = device
    try:  # the options given as arguments win over the same fields in `overrides`
        changes = parse_overrides(overrides) if isinstance(overrides, list) else dict(overrides or {})
        if set(changes) & set(extra):  # a bad value is refused even where an option replaces it
            apply_overrides(spec, changes)
        spec = apply_overrides(spec, {**changes, **extra})
    except OverrideError as exc:
        raise TrainingError(str(exc)) from None
    run_dir = Path(run_dir) if run_dir is not None else _default_run_dir(spec, seed)
    if RunDir(run_dir).exists():
        raise TrainingError(
            f"{run_dir} already holds a run; continue it with --resume {run_dir} or pick another --run-dir"
        )
    if run_dir.exists() and not run_dir.is_dir():
        raise TrainingError(f"{run_dir} is a file, not a folder: pick another --run-dir")
    if run_dir.is_dir() and any(run_dir.iterdir()):  # a run's files would mix with what is there
        raise TrainingError(f"{run_dir} holds other files: give a new or an empty folder as --run-dir")
    if threads is not None and threads > machine.usable_cores():
        log(
            f"warning: {threads} threads on {machine.usable_cores()} usable cores: threads that share a core "
            "slow every update down; fewer is faster"
        )
    if threads is None:  # the cores other processes leave free: more threads than cores is the costly mistake
        threads, why = machine.threads_per_worker(1)
        if threads < machine.usable_cores():
            log(f"threads: {why} (threads= to choose)")
    runtime = resolve_runtime(spec.train, spec.train.total_steps, 0, threads, log)
    trainer = Trainer(
        spec, run_dir, seed, spec.train.total_steps, progress, runtime, on_eval=on_eval, should_stop=should_stop
    )
    trainer.files.create(
        spec_text,
        {
            "spec": spec.model_dump(mode="json"),
            "spec_dir": str(spec.base_dir),
            "seed": seed,
            "total_steps": spec.train.total_steps,
            "threads": threads,
            "obs_dim": trainer.agent.actor.obs_dim,
            "runtime": runtime.as_dict(),  # what actually ran: device, compile, precision, CPU, threads
            "runtime_history": [{"from_step": 0, **runtime.as_dict()}],
            **({"overrides": changes} if changes else {}),  # `bsn results export` asks such a run for a label
            **({"task_derived": derived} if (derived := task_derived(trainer.env)) else {}),
        },
    )
    log(f"training {spec.name} (seed {seed}) for {spec.train.total_steps} steps -> {run_dir}")
    return trainer.run(log)


def task_derived(env) -> dict:
    """What a bsn task env derived from its robot model (forward weight, servo gains, standing pose);
    {} for a Gymnasium env, whose registration fixes everything."""
    derived = getattr(env.unwrapped, "derived", None)
    return derived() if callable(derived) else {}


def derived_changes(recorded: dict | None, now: dict) -> str:
    """The task values a run recorded that the code now derives otherwise, in words ("" when none).
    Numbers match to 1e-6 relative: they come out of a contact simulation."""
    changes = []
    for key, was in (recorded or {}).items():
        new = now.get(key)
        try:
            same = was == new or (
                new is not None
                and np.shape(was) == np.shape(new)
                and bool(np.allclose(np.asarray(was, float), np.asarray(new, float), rtol=1e-6, atol=1e-9))
            )
        except (TypeError, ValueError):  # not numbers: equal or not, as compared above
            same = False
        if not same:
            changes.append(f"{key} {was} when it started, {new} now")
    return "; ".join(changes)


def _unresumable_task(run_dir: Path, config: dict, env) -> str:
    """Why a run's task env cannot continue it exactly ("" when it can)."""
    recorded, now = config.get("task_derived"), task_derived(env)
    if recorded is None and not now:
        return ""  # a Gymnasium env
    if (recorded or {}).get("joint_reference") != "file":  # made before commit 046f85e fixed qpos0
        shifted = getattr(env.unwrapped, "shifted_before_046f85e", None)
        if callable(shifted) and shifted():
            return (
                f"{run_dir} was trained before commit 046f85e, when bsn moved MuJoCo's qpos0 to the start pose: "
                "its robot stood in the file's zero pose with its joint ranges shifted, a different robot from "
                "the one this version builds. Train it again as a new run"
            )
    changed = derived_changes(recorded, now)
    if changed:
        return (
            f"{run_dir} cannot resume exactly: this version of bsn derives its task differently ({changed}). "
            "Name the run's values in a copy of its spec.yaml and train that as a new run, or resume with the "
            "bsn and mujoco versions in its versions.json"
        )
    return ""


def planned_updates(cfg, total_steps: int, from_step: int = 0) -> int:
    """Gradient updates a run does from `from_step` to `total_steps` (updates start once
    `learning_starts` transitions, and a batch, are in the buffer)."""
    first = max(cfg.learning_starts, cfg.batch_size, from_step + 1)
    return max(0, total_steps - first + 1) * cfg.utd_ratio


def resolve_runtime(cfg, total_steps: int, from_step: int, threads: int | None, log=print) -> runtimes.Runtime:
    """The run's Runtime, with one line for each choice `auto` made and a warning for emulated bf16;
    sets torch's thread count to `threads` (None: leaves it)."""
    if threads:
        torch.set_num_threads(threads)
    try:
        runtime = runtimes.for_config(cfg, planned_updates(cfg, total_steps, from_step))
    except runtimes.DeviceError as exc:
        raise TrainingError(str(exc)) from None
    where = runtime.gpu or f"{runtime.cpu_model} ({runtime.cpu_capability}, {runtime.threads} threads)"
    log(f"update: {'compiled' if runtime.compile else 'eager'}, {runtime.precision}, on {runtime.device}: {where}")
    for name, reason in (("compile", runtime.compile_reason), ("precision", runtime.precision_reason)):
        if reason != "set in the spec":
            log(f"  train.{name}={reason}")
    return runtime


def resume(
    run_dir: str | Path,
    *,
    steps: int | None = None,
    device: str | None = None,
    progress: bool = True,
    log: Callable[[str], None] = print,
    on_eval: Callable[[dict], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    on_resume: Callable[[int], None] | None = None,
) -> TrainResult:
    """Continue a run from its newest checkpoint, exactly where it stopped (`on_eval`, `should_stop`:
    as in `train`). `on_resume(step)` is called once every check has passed, before training goes on
    from the checkpoint's step (bsn compare drops the evaluations recorded after it there)."""
    run_dir = Path(run_dir)
    try:
        spec, config = RunDir(run_dir).spec()
    except RunError as exc:
        raise TrainingError(str(exc)) from None
    found = RunDir(run_dir).checkpoints()
    if not found:
        raise TrainingError(f"{run_dir}: no checkpoint to resume from")
    try:
        state = checkpoint.load(found[-1])
    except checkpoint.CheckpointError as exc:
        older = (
            f"; the previous checkpoint {found[-2].name} is intact: delete the damaged one to resume from it"
            if len(found) > 1
            else ""
        )
        raise TrainingError(f"{exc}{older}") from None
    # Everything is checked, and the checkpoint loaded, before config.json changes: a resume that
    # cannot start leaves the run as it was.
    total, at = int(config["total_steps"]), int(state["step"])
    try:
        if steps is not None and steps != total:
            if steps < at:
                raise TrainingError(
                    f"{run_dir} is at step {at:,} already: --steps must be at least that, not {steps:,}"
                )
            total = steps
            spec = apply_overrides(spec, {"total_steps": steps})
            config["total_steps"] = steps
            config["spec"] = spec.model_dump(mode="json")
        if device is not None:
            spec = apply_overrides(spec, {"device": device})
    except OverrideError as exc:
        raise TrainingError(str(exc)) from None
    runtime = resolve_runtime(spec.train, total, at, config.get("threads"), log)
    stored = int(state["buffer"].get("size", 0))
    trainer = Trainer(
        spec,
        run_dir,
        int(config["seed"]),
        total,
        progress,
        runtime,
        min_buffer_capacity=stored,
        on_eval=on_eval,
        should_stop=should_stop,
    )
    refused = _unresumable_task(run_dir, config, trainer.env)
    if refused:
        trainer.env.close()
        trainer.eval_env.close()
        raise TrainingError(refused)
    try:
        trainer.load_checkpoint(state)
    except (RuntimeError, KeyError, ValueError) as exc:  # e.g. a checkpoint of other network sizes
        raise TrainingError(f"{found[-1]} does not fit this run's spec: {str(exc).splitlines()[0]}") from None
    config["runtime"] = runtime.as_dict()
    config.setdefault("runtime_history", []).append({"from_step": at, **runtime.as_dict()})
    trainer.files.write_config(config)
    if on_resume is not None:
        on_resume(trainer.step)
    log(f"resuming {spec.name} at step {trainer.step} of {total} -> {run_dir}")
    return trainer.run(log)
