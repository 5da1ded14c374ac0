"""BSACAgent: the networks, temperatures and optimisers of one run, and its update step.

The update reads like SAC (CleanRL's sac_continuous_action): targets without
grad, twin-critic regression, actor loss through the reparameterised joint sample,
temperature loss, Polyak averaging. A one-tactic graph makes it exactly SAC.
`train.compile` runs the same update as one compiled graph (bsn/compiled_update.py).
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from bsn.graph.strategy import StrategyGraph
from bsn.policy.actor import FactorizedActor, build_actor
from bsn.policy.critics import QEnsemble, ValueNet
from bsn.policy.networks import EnsembleMLP
from bsn.spec.models import PolicySettings, TrainConfig
from bsn.training import compiled_update, losses
from bsn.training.buffer import Batch


def _adam(params, lr: float) -> torch.optim.Adam:
    params = list(params)
    try:  # the fused CPU kernel saves a measurable share of the update
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError):  # pragma: no cover - older torch builds
        return torch.optim.Adam(params, lr=lr)


class _FusedAdamStep:
    """`opt.step()` of a fused Adam without its per-call bookkeeping.

    torch.optim.Adam regroups its parameters, gradients and state by device and dtype on every
    call (about 0.3 ms for the ~20 tensors of an agent, more than the fused kernel itself). This
    calls the same kernel with the lists built once. The state stays in `opt`, so state_dict and
    load_state_dict are unchanged: when `opt`'s state tensors or groups are replaced (a loaded
    checkpoint, an added group) the lists are rebuilt. Adam's step hooks are not run.
    """

    def __init__(self, opt: torch.optim.Optimizer):
        self.opt = opt
        self.groups: list[tuple] = []  # empty: Adam's own step (before the state exists, or not plain Adam)

    def _current(self) -> bool:
        """Do the cached lists still point at `opt`'s groups and state tensors, with plain settings?"""
        if len(self.groups) != len(self.opt.param_groups):
            return False
        for (group, params, exp_avgs, *_), live in zip(self.groups, self.opt.param_groups, strict=True):
            state = self.opt.state.get(params[0], {})
            if live is not group or state.get("exp_avg") is not exp_avgs[0] or group["amsgrad"]:
                return False
        return True

    def _build(self) -> list[tuple]:
        groups = []
        for group in self.opt.param_groups:
            states = [self.opt.state.get(p, {}) for p in group["params"]]
            plain = group.get("fused") and not group["amsgrad"] and not group.get("decoupled_weight_decay")
            if not plain or isinstance(group["lr"], torch.Tensor) or not all("exp_avg" in st for st in states):
                return []  # Adam's own step: not plain fused Adam, or a parameter's state is still missing
            exp_avgs, exp_avg_sqs, steps = ([st[k] for st in states] for k in ("exp_avg", "exp_avg_sq", "step"))
            groups.append((group, list(group["params"]), exp_avgs, exp_avg_sqs, steps))
        return groups

    def __call__(self) -> None:
        if not (self.groups and self._current()):
            self.opt.step()
            self.groups = self._build()
            return
        grads = [[p.grad for p in params] for _, params, *_ in self.groups]
        if any(g is None for gs in grads for g in gs):
            self.opt.step()  # a parameter without a gradient this step: Adam's own path skips it
            return
        for (group, params, exp_avgs, exp_avg_sqs, steps), group_grads in zip(self.groups, grads, strict=True):
            beta1, beta2 = group["betas"]
            torch._foreach_add_(steps, 1)
            torch._fused_adam_(
                params,
                group_grads,
                exp_avgs,
                exp_avg_sqs,
                [],
                steps,
                amsgrad=False,
                lr=group["lr"],
                beta1=beta1,
                beta2=beta2,
                weight_decay=group["weight_decay"],
                eps=group["eps"],
                maximize=group["maximize"],
            )


def _merge_alpha_optimizer(actor_opt: dict, alpha_opt: dict) -> dict:
    """An actor-optimiser state with the old separate temperature optimiser as its second group."""
    (actor_group,), (alpha_group,) = actor_opt["param_groups"], alpha_opt["param_groups"]
    index = len(actor_group["params"])
    state = dict(actor_opt["state"])
    if 0 in alpha_opt["state"]:
        state[index] = alpha_opt["state"][0]
    return {"state": state, "param_groups": [actor_group, {**alpha_group, "params": [index]}]}


class BSACAgent(nn.Module):
    def __init__(self, graph: StrategyGraph, obs_dim: int, policy: PolicySettings, cfg: TrainConfig):
        super().__init__()
        self.cfg = cfg
        self.actor: FactorizedActor = build_actor(graph, obs_dim, policy)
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
        # The temperature is a second parameter group of the actor's optimiser: its loss reads the
        # log-probs detached and the actor loss reads alpha detached, so one backward pass and one
        # fused Adam step give both exactly the updates of two separate optimisers, at one call's cost.
        groups = [{"params": list(self.actor.parameters()), "lr": cfg.actor_lr}]
        if self.tunes_alpha:
            groups.append({"params": [self.log_alpha], "lr": cfg.alpha_lr})
        self.actor_opt = _adam(groups, cfg.actor_lr)
        critic_params = list(self.critic.parameters()) + (list(self.value.parameters()) if self.value else [])
        self.critic_opt = _adam(critic_params, cfg.critic_lr)
        self._actor_step, self._critic_step = _FusedAdamStep(self.actor_opt), _FusedAdamStep(self.critic_opt)
        # train.compile: set when torch.compile failed at the first update (the update then runs eagerly)
        self.compile_error: str | None = None
        self._compiled = False
        if cfg.precision == "bfloat16":
            for module in self.modules():
                if isinstance(module, EnsembleMLP):
                    module.compute_dtype = torch.bfloat16

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.detach().exp()

    def _critic_losses(self, batch: Batch, alpha: torch.Tensor):
        """(loss to minimise, Q loss, V loss, Q(s, a)) for the critics (and V for the paper preset)."""
        cfg = self.cfg
        if self.value is None:
            target = losses.q_target(
                batch, self.actor, self.critic_target, alpha, cfg.gamma, cfg.reward_scale, cfg.entropy
            )
        else:
            target = losses.v_target_q_target(batch, self.value_target, cfg.gamma, cfg.reward_scale)
        q_loss, q = losses.critic_loss(self.critic, batch, target)
        v_loss = torch.zeros(())
        if self.value is not None:
            v_loss = losses.value_loss(self.value, self.critic, self.actor, batch.obs, alpha, cfg.entropy)
        return q_loss + v_loss, q_loss, v_loss, q

    def _actor_losses(self, obs: torch.Tensor, alpha: torch.Tensor):
        """(actor loss, temperature loss, joint log-prob, node log-probs) on a fresh reparameterised sample."""
        pi = self.actor(obs)
        q_pi = self.critic(obs, pi.action).min(0).values
        a_loss = losses.actor_loss(pi, q_pi, alpha, self.cfg.entropy)
        # Temperature: its gradient reaches only log_alpha, so it shares the actor's backward and step.
        t_loss = torch.zeros(())
        if self.tunes_alpha:
            t_loss = losses.temperature_loss(self.log_alpha, pi.node_log_prob, self.target_entropy)
        return a_loss, t_loss, pi.log_prob, pi.node_log_prob

    def update_targets(self) -> None:
        """Polyak averaging of the target networks (call under no_grad)."""
        if self.value is None:
            torch._foreach_lerp_(list(self.critic_target.parameters()), list(self.critic.parameters()), self.cfg.tau)
        else:
            torch._foreach_lerp_(list(self.value_target.parameters()), list(self.value.parameters()), self.cfg.tau)

    def _eager_update(self, batch: Batch, alpha: torch.Tensor):
        total_critic, q_loss, v_loss, q = self._critic_losses(batch, alpha)
        self.critic_opt.zero_grad(set_to_none=True)
        total_critic.backward()
        self._critic_step()

        # Actor: gradients flow from every tactic's log-prob and from Q into parents via children.
        self.critic.requires_grad_(False)
        a_loss, t_loss, log_prob, node_log_prob = self._actor_losses(batch.obs, alpha)
        self.actor_opt.zero_grad(set_to_none=True)
        (a_loss + t_loss).backward()
        self._actor_step()
        self.critic.requires_grad_(True)

        with torch.no_grad():
            self.update_targets()
        return total_critic, q_loss, v_loss, q, a_loss, t_loss, log_prob, node_log_prob

    def update(self, batch: Batch, want_metrics: bool = False) -> tuple[torch.Tensor, dict[str, float]]:
        """One gradient step on critics, actor and temperature. Returns (sum of losses, metrics)."""
        cfg, alpha = self.cfg, self.alpha
        outputs = None
        if cfg.compile and self.compile_error is None:  # the same update as one compiled graph
            lists = compiled_update.adam_lists(self.critic_opt), compiled_update.adam_lists(self.actor_opt)
            try:
                # Gradients come from torch.func inside; outside, no_grad makes it an inference graph
                # (no autograd graph around it, nothing saved for a backward that never runs).
                with torch.no_grad():
                    outputs, _ = compiled_update.compiled()(self, batch, alpha, *lists)
            except torch._dynamo.exc.BackendCompilerFailed as err:  # e.g. no C++ compiler: train on eagerly
                if self._compiled:
                    raise  # it compiled and ran before: a real error, not a missing toolchain
                # Raised while compiling, before the graph ran: nothing has been updated yet. Graph
                # breaks and other dynamo errors are bsn bugs and propagate.
                cause = getattr(err, "inner_exception", None) or err
                text = str(cause).strip()
                self.compile_error = f"{type(cause).__name__}: {text.splitlines()[0] if text else ''}"
            self._compiled = outputs is not None
        if outputs is None:
            outputs = self._eager_update(batch, alpha)
        total_critic, q_loss, v_loss, q, a_loss, t_loss, log_prob, node_log_prob = outputs
        check = (total_critic + a_loss + t_loss).detach()
        if not want_metrics:
            return check, {}
        metrics = {
            "losses/critic": q_loss.item(),
            "losses/actor": a_loss.item(),
            "losses/temperature": t_loss.item(),
            "charts/q_mean": q.mean().item(),
            "charts/log_prob": log_prob.mean().item(),
            "charts/alpha": self.alpha.mean().item(),
        }
        if self.value is not None:
            metrics["losses/value"] = v_loss.item()
        node_lp = node_log_prob.detach().mean(1)
        alphas = self.alpha.expand(node_lp.shape[0])
        for i, name in enumerate(self.actor.graph.order):
            metrics[f"tactic/{name}/log_prob"] = node_lp[i].item()
            metrics[f"tactic/{name}/entropy"] = -node_lp[i].item()
            metrics[f"tactic/{name}/alpha"] = alphas[i].item()
        return check, metrics

    # -- checkpoints -------------------------------------------------------------
    def training_state(self) -> dict:
        return {
            "modules": self.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
        }

    def load_training_state(self, state: dict) -> None:
        self.load_state_dict(state["modules"])
        actor_opt = state["actor_opt"]
        if "alpha_opt" in state:  # checkpoints from before the temperature joined the actor's optimiser
            actor_opt = _merge_alpha_optimizer(actor_opt, state["alpha_opt"])
        self.actor_opt.load_state_dict(actor_opt)
        self.critic_opt.load_state_dict(state["critic_opt"])

    def parameters_finite(self) -> bool:
        return all(bool(torch.isfinite(p).all()) for p in self.parameters())
