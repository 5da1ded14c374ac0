"""BSACAgent: the networks, temperatures and optimisers of one run, and its update step.

The update itself is written once, in bsn/training/update.py, which also runs it eagerly or as one
compiled graph (`train.compile`, `run_update`); the agent holds what it reads and writes, on the device
and in the precision its `Runtime` says (bsn/training/runtime.py). A one-tactic graph makes it exactly SAC.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from bsn.graph.strategy import StrategyGraph
from bsn.policy.actor import FactorizedActor, build_actor
from bsn.policy.critics import QEnsemble, RenormQEnsemble, ValueNet
from bsn.policy.networks import EnsembleMLP
from bsn.spec.models import PolicySettings, TrainConfig
from bsn.training import runtime as runtimes
from bsn.training.buffer import Batch
from bsn.training.update import EagerOptimizers, UpdateResult, metric_names, metrics, run_update

# What an update reports of its actor and temperature step.
ACTOR_FIELDS = ("actor_loss", "temperature_loss", "log_prob", "node_log_prob")


def _adam(params, lr: float, betas: tuple[float, float]) -> torch.optim.Adam:
    """torch's Adam with the fused kernel (its state layout is what bsn's Adam steps read)."""
    return torch.optim.Adam(list(params), lr=lr, betas=betas, fused=True)


def _merge_alpha_optimizer(actor_opt: dict, alpha_opt: dict) -> dict:
    """An actor-optimiser state with the old separate temperature optimiser as its second group."""
    (actor_group,), (alpha_group,) = actor_opt["param_groups"], alpha_opt["param_groups"]
    index = len(actor_group["params"])
    state = dict(actor_opt["state"])
    if 0 in alpha_opt["state"]:
        state[index] = alpha_opt["state"][0]
    return {"state": state, "param_groups": [actor_group, {**alpha_group, "params": [index]}]}


class BSACAgent(nn.Module):
    """`runtime`: where and how the update runs (default: resolved from `cfg` for an unknown number of
    updates, i.e. eager unless `cfg.compile` is true)."""

    def __init__(
        self,
        graph: StrategyGraph,
        obs_dim: int,
        policy: PolicySettings,
        cfg: TrainConfig,
        runtime: runtimes.Runtime | None = None,
    ):
        super().__init__()
        self.cfg = cfg
        self.runtime = runtime or runtimes.for_config(cfg)
        self.actor: FactorizedActor = build_actor(graph, obs_dim, policy)
        if cfg.algorithm == "crossq":  # batch-renormalised critics and no target networks
            renorm = cfg.batch_renorm.model_dump()
            self.critic = RenormQEnsemble(obs_dim, graph.action_dim, tuple(cfg.critic_hidden), renorm)
            self.critic_target = None
        else:
            self.critic = QEnsemble(obs_dim, graph.action_dim, tuple(cfg.critic_hidden))
            self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        if cfg.value_network:
            self.value = ValueNet(obs_dim, tuple(cfg.critic_hidden))
            self.value_target = copy.deepcopy(self.value).requires_grad_(False)
        else:
            self.value = self.value_target = None
        dims = torch.tensor(self.actor.node_action_dims, dtype=torch.float32)
        per_node = cfg.temperature == "per_node"
        self.register_buffer("target_entropy", -cfg.target_entropy_scale * (dims if per_node else dims.sum().view(1)))
        n_alpha = len(dims) if per_node else 1
        self.tunes_alpha = cfg.alpha == "auto"
        init = cfg.init_alpha if self.tunes_alpha else float(cfg.alpha)
        self.log_alpha = nn.Parameter(torch.full((n_alpha,), float(init)).log(), requires_grad=self.tunes_alpha)
        self.to(self.runtime.torch_device)  # before the optimisers, which hold the parameters
        # The temperature is a second parameter group of the actor's optimiser: its loss reads the
        # log-probs detached and the actor loss reads alpha detached, so one backward pass and one
        # fused Adam step give both exactly the updates of two separate optimisers, at one call's cost.
        groups = [{"params": list(self.actor.parameters()), "lr": cfg.actor_lr}]
        if self.tunes_alpha:
            groups.append({"params": [self.log_alpha], "lr": cfg.alpha_lr})
        betas = tuple(cfg.adam_betas)
        self.actor_opt = _adam(groups, cfg.actor_lr, betas)
        critic_params = list(self.critic.parameters()) + (list(self.value.parameters()) if self.value else [])
        self.critic_opt = _adam(critic_params, cfg.critic_lr, betas)
        # Updates done (the policy delay counts them; checkpoints keep it), and the last actor step's
        # result, which the metrics of an update without one report.
        self.updates = 0
        self._last_actor_step: dict[str, torch.Tensor] | None = None
        self.eager_optimizers = EagerOptimizers(self)
        # set when torch.compile failed at the first update (the update then runs eagerly)
        self.compile_error: str | None = None
        self.compiled_once = False  # the compiled update has run: a later compiler error is a real one
        if self.runtime.precision == "bfloat16":
            for module in self.modules():
                if isinstance(module, (EnsembleMLP, RenormQEnsemble)):
                    module.compute_dtype = torch.bfloat16

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.detach().exp()

    @property
    def device(self) -> torch.device:
        return self.log_alpha.device

    def update(self, batch: Batch, want_metrics: bool = False) -> tuple[torch.Tensor, dict[str, float]]:
        """One gradient step on the critics, and on the actor and temperature when the policy delay says
        so. Returns (a scalar that is finite only if every loss is, the named metrics when `want_metrics`;
        an update without an actor step reports the last actor step's actor metrics, NaN before any)."""
        alpha = self.alpha
        self.updates += 1
        actor_due = self.updates % self.cfg.policy_delay == 0
        result = run_update(self, batch, alpha, actor_due)
        losses_sum = result.losses_sum()
        if actor_due and self.cfg.policy_delay > 1:  # detached: copies and checkpoints hold no autograd graph
            self._last_actor_step = {name: getattr(result, name).detach() for name in ACTOR_FIELDS}
        if not want_metrics:
            return losses_sum, {}
        if not actor_due:
            result = self._with_last_actor_step(result)
        return losses_sum, metrics(result, self.alpha, self.actor.graph.order, self.value is not None)

    def _with_last_actor_step(self, result: UpdateResult) -> UpdateResult:
        last = self._last_actor_step
        if last is None:
            nan = result.actor_loss.new_full((), float("nan"))
            return result._replace(
                actor_loss=nan,
                temperature_loss=nan,
                log_prob=result.log_prob + nan,
                node_log_prob=result.node_log_prob + nan,
            )
        return result._replace(**last)

    def metric_names(self) -> list[str]:
        """The names `update(..., want_metrics=True)` returns, in column order."""
        return metric_names(self.actor.graph.order, self.value is not None)

    # -- checkpoints -------------------------------------------------------------
    def training_state(self) -> dict:
        return {
            "modules": self.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "updates": self.updates,
            # what the metrics of updates without an actor step report (CrossQ), so a resumed run logs
            # what the run straight through does
            "last_actor_step": self._last_actor_step,
        }

    def load_training_state(self, state: dict) -> None:
        self.load_state_dict(state["modules"])
        actor_opt = state["actor_opt"]
        if "alpha_opt" in state:  # checkpoints from before the temperature joined the actor's optimiser
            actor_opt = _merge_alpha_optimizer(actor_opt, state["alpha_opt"])
        self.actor_opt.load_state_dict(actor_opt)
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.updates = int(state.get("updates", 0))  # older checkpoints: SAC, no policy delay to keep
        self._last_actor_step = state.get("last_actor_step")

    def parameters_finite(self) -> bool:
        return all(bool(torch.isfinite(p).all()) for p in self.parameters())
