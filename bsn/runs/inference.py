"""Trained policies out of run directories, for evaluation, export and code generation."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from bsn.graph.resolve import resolve
from bsn.graph.strategy import StrategyGraph
from bsn.policy.actor import DeterministicPolicy, FactorizedActor, build_actor
from bsn.spec.models import Spec
from bsn.storage import checkpoint
from bsn.storage.run_dir import RunDir, RunError


def actor_weights(state: dict) -> dict[str, torch.Tensor]:
    """The actor's state_dict inside a checkpoint (keys as FactorizedActor.state_dict())."""
    modules = state["agent"]["modules"]
    return {k.removeprefix("actor."): v for k, v in modules.items() if k.startswith("actor.")}


@dataclass
class LoadedPolicy:
    spec: Spec
    graph: StrategyGraph
    actor: FactorizedActor
    step: int
    checkpoint: Path

    @property
    def deterministic(self) -> DeterministicPolicy:
        return DeterministicPolicy(self.actor).eval()


def load_policy(run_dir: Path, checkpoint_path: Path | None = None) -> LoadedPolicy:
    """The actor of a run's newest (or a given) checkpoint, ready for inference."""
    run = RunDir(run_dir)
    spec, config = run.spec()
    path = checkpoint_path or run.newest_checkpoint()
    try:
        state = checkpoint.load(path)
    except checkpoint.CheckpointError as exc:
        raise RunError(str(exc)) from None
    graph = resolve(spec)
    weights = actor_weights(state)
    obs_dim = config.get("obs_dim")
    if obs_dim is None:  # runs written before obs_dim was recorded: read it off the first layer
        first = weights.get("encoder.w_shared", weights["blocks.0.w_shared"])
        obs_dim = first.shape[0]
    actor = build_actor(graph, int(obs_dim), spec.policy)
    actor.load_state_dict(weights)
    actor.eval()
    return LoadedPolicy(spec, graph, actor, int(state["step"]), Path(path))


@dataclass
class RunEvaluation:
    """Returns of a run's deterministic policy over seeded episodes (and of a recorded episode)."""

    name: str
    step: int
    seed: int
    returns: list[float]
    video: Path | None = None
    video_return: float | None = None


def evaluate_run(
    run_dir: Path,
    episodes: int = 10,
    seed: int = 0,
    device: str = "cpu",
    video: Path | None = None,
    color_tactics: bool = False,
) -> RunEvaluation:
    """Episode k reset with seed `seed + k`; with `video`, one more episode (seed `seed`) is rendered to
    it. The environment is closed whatever happens. Raises RunError, EnvError, DeviceError, RenderError."""
    from bsn.training.envs import make_training_env
    from bsn.training.evaluation import evaluate
    from bsn.training.runtime import resolve_device

    torch_device = torch.device(resolve_device(device))
    loaded = load_policy(run_dir)
    net = loaded.deterministic.to(torch_device)

    def policy(obs):
        with torch.no_grad():
            return net(torch.as_tensor(obs, dtype=torch.float32, device=torch_device)[None])[0].cpu().numpy()

    env = make_training_env(loaded.spec)
    try:
        result = RunEvaluation(loaded.spec.name, loaded.step, seed, evaluate(policy, env, episodes, seed))
        if video is not None:
            from bsn.runs.video import record_episode

            graph = loaded.graph if color_tactics else None
            result.video, result.video_return = video, record_episode(env, policy, seed, video, graph=graph)
    finally:
        env.close()
    return result
