"""The SAC / BSAC / CrossQ update, written once: critic step, actor and temperature step, target update.

`actor_critic_update` is the sequence (CleanRL's sac_continuous_action, applied to the BSN's joint policy):
  1. targets without gradients: y = scale*r + gamma*(1-d)*(min_k Q'_k(s', a') - E(s')), or V'(s') for
     the paper's SAC-v1 layout;
  2. one gradient step on the twin critics' TD loss (plus the V loss for the paper preset);
  3. one gradient step on the actor loss E[E(s) - min_k Q_k(s, a~pi)] against the updated critics, and
     on the temperature loss (its gradient reaches only log alpha, so it shares the actor's step);
     (`update_order: actor_first`, the authors' order, swaps 2 and 3: all targets are taken before
     either step, so V, the actor and Q all learn from the networks as they were, as in their code);
  4. Polyak averaging of the target networks.
`algorithm: crossq` (Bhatt et al. 2024) changes three things: the critics have no target networks and
take (s, a) and (s', a') in one batch-renormalised training pass whose next-state half, detached, is
the target (1 and 2 in one); the pass's batch statistics join the running ones after the critic step;
and the actor and temperature step (3, against the critics in evaluation mode) only on every
`policy_delay`-th update. There is nothing to average in 4.
How a gradient step is taken is the only thing that differs between the two forms (the optimisers
passed in): `EagerOptimizers` (backward() and torch's fused Adam kernel) and `FunctionalOptimizers`
(torch.func gradients and the written-out Adam, so `torch.compile` captures the whole update as one
graph, `compiled()`). `run_update` picks the form for an agent: compiled where its runtime says so
and the compiler works, eager otherwise.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import NamedTuple

import torch
from torch.func import functional_call, grad_and_value

from bsn.training import losses
from bsn.training.adam import AdamGroup, adam_, adam_lists, fused_adam_


class UpdateResult(NamedTuple):
    """What one update computed (tensors; read them with `metrics`)."""

    critic_total: torch.Tensor  # the critics' objective: Q loss (+ V loss)
    q_loss: torch.Tensor
    v_loss: torch.Tensor
    q: torch.Tensor  # [2, B] Q(s, a) of the batch
    actor_loss: torch.Tensor
    temperature_loss: torch.Tensor
    log_prob: torch.Tensor  # [B] joint log pi of the fresh sample
    node_log_prob: torch.Tensor  # [m, B] per tactic, graph order

    def losses_sum(self) -> torch.Tensor:
        """The sum of every loss, detached: finite only if every loss is (the trainer's NaN check)."""
        return (self.critic_total + self.actor_loss + self.temperature_loss).detach()


def metric_names(tactics: list[str], value_network: bool) -> list[str]:
    """The update's metrics, in metrics.csv's column order (README: Metric names)."""
    names = ["losses/critic", "losses/actor", "losses/temperature"] + (["losses/value"] if value_network else [])
    names += ["charts/q_mean", "charts/log_prob", "charts/alpha"]
    for node in tactics:
        names += [f"tactic/{node}/log_prob", f"tactic/{node}/entropy", f"tactic/{node}/alpha"]
    return names


def metrics(result: UpdateResult, alpha: torch.Tensor, tactics: list[str], value_network: bool) -> dict[str, float]:
    """Named metrics of one update (`alpha`: the temperature after it, [1] or [m])."""
    values = {
        "losses/critic": result.q_loss.item(),
        "losses/actor": result.actor_loss.item(),
        "losses/temperature": result.temperature_loss.item(),
        **({"losses/value": result.v_loss.item()} if value_network else {}),
        "charts/q_mean": result.q.mean().item(),
        "charts/log_prob": result.log_prob.mean().item(),
        "charts/alpha": alpha.mean().item(),
    }
    node_lp = result.node_log_prob.detach().mean(1)
    alphas = alpha.expand(node_lp.shape[0])
    for i, name in enumerate(tactics):
        values[f"tactic/{name}/log_prob"] = node_lp[i].item()
        values[f"tactic/{name}/entropy"] = -node_lp[i].item()
        values[f"tactic/{name}/alpha"] = alphas[i].item()
    return values


def actor_critic_update(agent, batch, alpha: torch.Tensor, optimizers, actor_due: bool = True) -> UpdateResult:
    """One update of `agent` (a BSACAgent) in place. `alpha` is the temperature before the update,
    detached; `optimizers` take the gradient steps (EagerOptimizers or FunctionalOptimizers); `actor_due`: whether
    this update also steps the actor and the temperature (every `policy_delay`-th update). Without
    it, the result's actor fields are zeros (the agent reports its last actor step's instead)."""
    cfg = agent.cfg
    crossq = cfg.algorithm == "crossq"
    # Every target from the networks as they are before this update.
    v_target = target = next_pi = None
    if crossq:  # a' ~ pi(.|s'); the target itself comes from the critics' joint pass in their step
        with torch.no_grad():
            next_pi = agent.actor(batch.next_obs)
    elif agent.value is None:
        target = losses.q_target(
            batch, agent.actor, agent.critic_target, alpha, cfg.gamma, cfg.reward_scale, cfg.entropy
        )
    else:
        target = losses.q_target_from_value(batch, agent.value_target, cfg.gamma, cfg.reward_scale)
        v_target = losses.value_target(agent.critic, agent.actor, batch.obs, alpha, cfg.entropy)

    def critic_objective(critic, value):
        stats = ()
        if crossq:
            q_loss, q, stats = losses.crossq_critic_loss(
                critic, batch, next_pi, alpha, cfg.gamma, cfg.reward_scale, cfg.entropy
            )
        else:
            q_loss, q = losses.critic_loss(critic, batch, target)
        v_loss = q_loss.new_zeros(())
        if value is not None:
            v_loss = losses.value_regression(value, batch.obs, v_target)
        return q_loss + v_loss, (q_loss, v_loss, q, stats)

    # The actor's gradients flow from every tactic's log-prob, and from Q into parents via children.
    # CrossQ's critics read their running statistics here (evaluation mode).
    def actor_objective(actor, log_alpha):
        pi = actor(batch.obs)
        q_pi = agent.critic(batch.obs, pi.action).min(0).values
        a_loss = losses.actor_loss(pi, q_pi, alpha, cfg.entropy)
        t_loss = a_loss.new_zeros(())
        if log_alpha is not None:  # the temperature's loss reads the log-probs detached
            t_loss = losses.temperature_loss(log_alpha, pi.node_log_prob, agent.target_entropy)
        return a_loss + t_loss, (a_loss, t_loss, pi.log_prob, pi.node_log_prob)

    def critic_step():
        critic_total, (q_loss, v_loss, q, stats) = optimizers.critic_step(critic_objective)
        if stats:  # CrossQ: the pass's batch statistics join the running ones after the step
            agent.critic.commit(stats)
        return critic_total, q_loss, v_loss, q

    def actor_step():
        if not actor_due:
            zero, batch_size = alpha.new_zeros(()), batch.obs.shape[0]
            return (
                zero,
                zero,
                alpha.new_zeros(batch_size),
                alpha.new_zeros(len(agent.actor.node_action_dims), batch_size),
            )
        return optimizers.actor_step(actor_objective)[1]

    if cfg.update_order == "critics_first":  # the actor is trained against the updated critics
        critic_total, q_loss, v_loss, q = critic_step()
        a_loss, t_loss, log_prob, node_log_prob = actor_step()
    else:  # "actor_first" (the authors' code): the actor against the critics before their step
        a_loss, t_loss, log_prob, node_log_prob = actor_step()
        critic_total, q_loss, v_loss, q = critic_step()
    with torch.no_grad():
        update_targets(agent)
    return UpdateResult(critic_total, q_loss, v_loss, q, a_loss, t_loss, log_prob, node_log_prob)


def update_targets(agent) -> None:
    """Step 4, Polyak averaging: target <- (1 - tau) target + tau online, for the twin critics (or V for
    the paper's layout). CrossQ has no target networks."""
    if agent.cfg.algorithm == "crossq":
        return
    online, target = (agent.critic, agent.critic_target) if agent.value is None else (agent.value, agent.value_target)
    torch._foreach_lerp_(list(target.parameters()), list(online.parameters()), agent.cfg.tau)


class EagerOptimizers:
    """Gradient steps with backward() and torch's fused Adam kernel on the agent's optimisers."""

    def __init__(self, agent):
        self.agent = agent

    @staticmethod
    def _step(opt: torch.optim.Optimizer) -> None:
        for group in adam_lists(opt):
            fused_adam_(group, [p.grad for p in group.params])

    def critic_step(self, objective: Callable):
        agent = self.agent
        loss, aux = objective(agent.critic, agent.value)
        agent.critic_opt.zero_grad(set_to_none=True)
        loss.backward()
        self._step(agent.critic_opt)
        return loss, aux

    def actor_step(self, objective: Callable):
        agent = self.agent
        agent.critic.requires_grad_(False)  # Q only passes gradients to the action
        try:
            loss, aux = objective(agent.actor, agent.log_alpha if agent.tunes_alpha else None)
            agent.actor_opt.zero_grad(set_to_none=True)
            loss.backward()
            self._step(agent.actor_opt)
        finally:
            agent.critic.requires_grad_(True)
        return loss, aux


class FunctionalOptimizers:
    """Gradient steps with torch.func and the written-out Adam, for `torch.compile` (one graph).

    The Adam bias-correction scalars are collected in `scalars` and returned from the compiled
    function only so that Inductor stores each once: a 0-dim value that is not a graph output is
    inlined into every loop that reads it, and in the vectorised Adam loops that meant two double
    `pow`s per 16 elements (~0.3 ms of a 2.7 ms walker2d_1p update)."""

    def __init__(self, agent, critic_groups: list[AdamGroup], actor_groups: list[AdamGroup]):
        self.agent = agent
        self.critic_groups, self.actor_groups = critic_groups, actor_groups
        self.scalars: tuple[torch.Tensor, ...] = ()
        assert len(critic_groups) == 1 and len(actor_groups) == 1 + agent.tunes_alpha, "unexpected optimiser groups"

    def _adam(self, groups: list[AdamGroup], grads: list[torch.Tensor]) -> None:
        start = 0
        for group in groups:
            n = len(group.params)
            self.scalars += adam_(group, grads[start : start + n])
            start += n

    def critic_step(self, objective: Callable):
        agent = self.agent
        critic_names = [n for n, _ in agent.critic.named_parameters()]
        value_names = [n for n, _ in agent.value.named_parameters()] if agent.value is not None else []
        n_critic = len(critic_names)

        def differentiable(params):
            def critic(obs, action, **kwargs):  # Q with the weights being differentiated
                weights = dict(zip(critic_names, params[:n_critic], strict=True))
                return functional_call(agent.critic, weights, (obs, action), kwargs)

            value = None
            if agent.value is not None:

                def value(obs):
                    return functional_call(agent.value, dict(zip(value_names, params[n_critic:], strict=True)), (obs,))

            return objective(critic, value)

        params = self.critic_groups[0].params  # one group: Q (and V) weights
        grads, (loss, aux) = grad_and_value(differentiable, has_aux=True)([p.detach() for p in params])
        with torch.no_grad():
            self._adam(self.critic_groups, grads)
        return loss, aux

    def actor_step(self, objective: Callable):
        agent = self.agent
        actor_names = [n for n, _ in agent.actor.named_parameters()]
        n_actor = len(actor_names)

        def differentiable(params):
            def actor(obs):
                return functional_call(agent.actor, dict(zip(actor_names, params[:n_actor], strict=True)), (obs,))

            return objective(actor, params[n_actor] if agent.tunes_alpha else None)

        params = [p for group in self.actor_groups for p in group.params]  # the actor's, then log alpha
        grads, (loss, aux) = grad_and_value(differentiable, has_aux=True)([p.detach() for p in params])
        with torch.no_grad():
            self._adam(self.actor_groups, grads)
        return loss, aux


def functional_update(agent, batch, alpha: torch.Tensor, critic_groups, actor_groups, actor_due: bool = True):
    """`actor_critic_update` with FunctionalOptimizers; returns (UpdateResult, Adam's bias-correction scalars).
    Compiled once per value of `actor_due` (a Python bool: dynamo specialises on it)."""
    optimizers = FunctionalOptimizers(agent, critic_groups, actor_groups)
    result = actor_critic_update(agent, batch, alpha, optimizers, actor_due)
    return result, optimizers.scalars


def run_update(agent, batch, alpha: torch.Tensor, actor_due: bool) -> UpdateResult:
    """One update of `agent`, compiled where its runtime says so and the compiler works (a compiler
    that fails at the first update, e.g. no C++ toolchain, leaves the run eager from then on)."""
    result = None
    if agent.runtime.compile and agent.compile_error is None:
        result = _compiled_update(agent, batch, alpha, actor_due)
    if result is None:
        result = actor_critic_update(agent, batch, alpha, agent.eager_optimizers, actor_due)
    return result


def _compiled_update(agent, batch, alpha: torch.Tensor, actor_due: bool) -> UpdateResult | None:
    """The update as one compiled graph, or None when the compiler failed (then: eager from now on)."""
    critic_groups, actor_groups = adam_lists(agent.critic_opt), adam_lists(agent.actor_opt)
    device = agent.runtime.device
    if device == "cuda":  # CUDA graphs: the optimiser state is updated in place at fixed addresses
        for group in critic_groups + actor_groups:
            for t in (*group.exp_avgs, *group.exp_avg_sqs, *group.steps):
                torch._dynamo.mark_static_address(t)
        torch.compiler.cudagraph_mark_step_begin()
    try:
        # Gradients come from torch.func inside; outside, no_grad makes it an inference graph
        # (no autograd graph around it, nothing saved for a backward that never runs).
        with torch.no_grad():
            result, _ = compiled(device)(agent, batch, alpha, critic_groups, actor_groups, actor_due)
    except torch._dynamo.exc.BackendCompilerFailed as err:  # e.g. no C++ compiler: train on eagerly
        if agent.compiled_once:
            raise  # it compiled and ran before: a real error, not a missing toolchain
        # Raised while compiling, before the graph ran: nothing has been updated yet. Graph
        # breaks and other dynamo errors are bsn bugs and propagate.
        cause = getattr(err, "inner_exception", None) or err
        text = str(cause).strip()
        agent.compile_error = f"{type(cause).__name__}: {text.splitlines()[0] if text else ''}"
        return None
    agent.compiled_once = True
    return result


@functools.cache
def compiled(device: str = "cpu") -> Callable:
    """`functional_update` compiled once per process and device (dynamo specialises it per agent).
    fullgraph: a graph break is an error, not a silently slower half-eager update."""
    # AOTAutograd's graph CSE merges two identical `randn_like` calls into one draw: with the paper
    # preset, the V target's actor sample and the actor loss's sample (same observations, same
    # weights) would share their noise, where eager mode draws twice. Process-wide (the setting is
    # read when any graph compiles); other graphs only lose that one optimisation.
    torch._functorch.config.cse = False
    # Every agent (tests, benchmarks, `bsn compare` in one process) is one more compiled entry;
    # past the default 8, dynamo would stop compiling. Process-wide, like the CSE setting above.
    torch._dynamo.config.recompile_limit = max(torch._dynamo.config.recompile_limit, 64)
    # fallback_random: draw the actor's noise with aten's generator, so compiled and eager runs sample
    # alike (and a checkpoint's RNG state means the same in both). dynamic=False: an agent's shapes
    # never change, and dynamo's automatic dynamic shapes would compile a second agent in the same
    # process (tests, benchmarks) with symbolic sizes, into slower kernels.
    options: dict = {"fallback_random": True}
    if device == "cuda":
        # CUDA graphs (what mode="reduce-overhead" sets): one launch replays the whole update.
        options["triton.cudagraphs"] = True
    else:
        options["cpp_wrapper"] = True  # the code between the kernels is C++, not Python (~5% of the update)
    return torch.compile(functional_update, fullgraph=True, dynamic=False, options=options)
