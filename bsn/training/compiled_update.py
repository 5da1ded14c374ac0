"""The whole BSAC update as one torch.compile'd graph (`train.compile: true`).

The eager update (BSACAgent.update) is the reference: losses, then `backward()` and an
optimiser step, twice, then Polyak averaging. Compiled the same way, that is four graphs
with autograd, optimiser and Python bookkeeping between them, which on two CPU cores costs
as much as the arithmetic of the small networks. Here the gradients come from torch.func
(`grad_and_value`), and Adam and the Polyak step are written out, so dynamo captures
critic step -> actor step -> target update as one function that Inductor fuses; the
optimiser state stays in the agent's torch.optim.Adam objects (updated in place), so
checkpoints, `state_dict` and the eager path are unchanged.

Same arithmetic as the eager update up to float rounding, and the same random draws
(Inductor's `fallback_random` keeps the actor's noise on aten's generator, in program order).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import torch
from torch.func import functional_call, grad_and_value

from bsn.training import losses

# Per-agent scalars the graph reads: Adam's settings of each optimiser group.
AdamSettings = tuple[float, float, float, float]  # lr, beta1, beta2, eps


def adam_lists(opt: torch.optim.Optimizer) -> list[tuple[list, list, list, list, AdamSettings]]:
    """(params, exp_avgs, exp_avg_sqs, steps, settings) per group of a plain Adam, creating its state
    the way torch.optim.Adam does at its first step. Built per call: a loaded checkpoint replaces the
    state tensors."""
    lists = []
    # Unlike torch's Adam, every parameter is stepped (a parameter without a gradient would get a zero
    # one); in BSAC every parameter of both optimisers is reached by its loss.
    for group in opt.param_groups:
        if group["amsgrad"] or group["weight_decay"] or group["maximize"] or group.get("decoupled_weight_decay"):
            raise ValueError("the compiled update implements plain Adam only (no amsgrad, weight decay, maximize)")
        params = group["params"]
        for p in params:
            state = opt.state[p]
            if "step" not in state:  # Adam's lazy initialisation (fused: a float32 0-dim step)
                state["step"] = torch.zeros((), dtype=torch.float32)
                state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
        states = [opt.state[p] for p in params]
        beta1, beta2 = group["betas"]
        settings = (float(group["lr"]), float(beta1), float(beta2), float(group["eps"]))
        lists.append(
            (
                list(params),
                [s["exp_avg"] for s in states],
                [s["exp_avg_sq"] for s in states],
                [s["step"] for s in states],
                settings,
            )
        )
    return lists


def _adam_(params, grads, exp_avgs, exp_avg_sqs, steps, settings: AdamSettings) -> tuple[torch.Tensor, ...]:
    """torch.optim.Adam's step (the fused CPU kernel's formula), in place. Returns the group's
    bias-correction scalars, one per parameter, which the compiled function must return (see `update`)."""
    lr, beta1, beta2, eps = settings
    t = torch.stack(steps).double() + 1  # the kernel's scalars are doubles; the tensors stay float32
    step_size = lr / (1 - beta1**t)
    bias_correction2_sqrt = (1 - beta2**t).sqrt()
    for i, (p, g, m, v, step) in enumerate(zip(params, grads, exp_avgs, exp_avg_sqs, steps, strict=True)):
        step.add_(1)
        m.lerp_(g, 1 - beta1)
        v.mul_(beta2).addcmul_(g, g, value=1 - beta2)
        denom = v.sqrt() / bias_correction2_sqrt[i] + eps
        p.sub_(step_size[i] * m / denom)
    return step_size, bias_correction2_sqrt


def update(agent, batch, alpha: torch.Tensor, critic_lists, actor_lists):
    """One update of `agent` (a BSACAgent) in place; returns (losses and statistics as tensors, Adam's
    bias-correction scalars).

    The scalars are returned only so that Inductor stores each once: a 0-dim value that is not a
    graph output is inlined into every loop that reads it, and in the vectorised Adam loops that
    meant two double `pow`s per 16 elements (~0.3 ms of a 2.7 ms walker2d_1p update)."""
    cfg = agent.cfg
    critic_names = [n for n, _ in agent.critic.named_parameters()]
    value_names = [n for n, _ in agent.value.named_parameters()] if agent.value is not None else []
    assert len(critic_lists) == 1 and len(actor_lists) == 1 + agent.tunes_alpha, "unexpected optimiser groups"
    (critic_params, *critic_state, critic_settings) = critic_lists[0]  # one group: Q (and V) weights

    # -- critics (and V for the paper preset) --------------------------------------
    if agent.value is None:
        target = losses.q_target(
            batch, agent.actor, agent.critic_target, alpha, cfg.gamma, cfg.reward_scale, cfg.entropy
        )
    else:
        target = losses.v_target_q_target(batch, agent.value_target, cfg.gamma, cfg.reward_scale)
    n_critic = len(critic_names)

    def critic_objective(params):
        def critic(obs, action):  # Q with the weights being differentiated
            return functional_call(agent.critic, dict(zip(critic_names, params[:n_critic], strict=True)), (obs, action))

        q_loss, q = losses.critic_loss(critic, batch, target)
        v_loss = torch.zeros(())
        if agent.value is not None:

            def value(obs):
                return functional_call(agent.value, dict(zip(value_names, params[n_critic:], strict=True)), (obs,))

            v_loss = losses.value_loss(value, critic, agent.actor, batch.obs, alpha, cfg.entropy)
        return q_loss + v_loss, (q_loss, v_loss, q)

    critic_grads, (total_critic, (q_loss, v_loss, q)) = grad_and_value(critic_objective, has_aux=True)(
        [p.detach() for p in critic_params]
    )
    with torch.no_grad():
        adam_scalars = _adam_(critic_params, critic_grads, *critic_state, critic_settings)

    # -- actor and temperature, against the updated critics ---------------------------
    actor_names = [n for n, _ in agent.actor.named_parameters()]
    actor_params, *actor_state, actor_settings = actor_lists[0]

    def actor_objective(params):
        pi = functional_call(agent.actor, dict(zip(actor_names, params, strict=True)), (batch.obs,))
        q_pi = agent.critic(batch.obs, pi.action).min(0).values
        return losses.actor_loss(pi, q_pi, alpha, cfg.entropy), pi

    actor_grads, (a_loss, pi) = grad_and_value(actor_objective, has_aux=True)([p.detach() for p in actor_params])
    t_loss = torch.zeros(())
    with torch.no_grad():
        adam_scalars += _adam_(actor_params, actor_grads, *actor_state, actor_settings)
        if agent.tunes_alpha:  # the temperature's group: its loss reads the log-probs detached
            (log_alpha,), *alpha_state, alpha_settings = actor_lists[1]

            def temperature_objective(log_alpha):
                return losses.temperature_loss(log_alpha, pi.node_log_prob, agent.target_entropy)

            alpha_grad, t_loss = grad_and_value(temperature_objective)(log_alpha.detach())
            adam_scalars += _adam_([log_alpha], [alpha_grad], *alpha_state, alpha_settings)

        agent.update_targets()
    return (total_critic, q_loss, v_loss, q, a_loss, t_loss, pi.log_prob, pi.node_log_prob), adam_scalars


@functools.cache
def compiled() -> Callable:
    """`update` compiled once per process (dynamo specialises it per agent). fullgraph: a graph break
    is an error, not a silently slower half-eager update."""
    # AOTAutograd's graph CSE merges two identical `randn_like` calls into one draw: with the paper
    # preset, the V target's actor sample and the actor loss's sample (same observations, same
    # weights) would share their noise, where eager mode draws twice. Process-wide (the setting is
    # read when any graph compiles); other graphs only lose that one optimisation.
    torch._functorch.config.cse = False
    # Every agent (tests, benchmarks, `bsn compare` in one process) is one more compiled entry;
    # past the default 8, dynamo would stop compiling. Process-wide, like the CSE setting above.
    torch._dynamo.config.recompile_limit = max(torch._dynamo.config.recompile_limit, 64)
    # fallback_random: draw the actor's noise with aten's generator, so compiled and eager runs sample
    # alike (and a checkpoint's RNG state means the same in both). cpp_wrapper: the code between the
    # kernels is C++, not Python (~5% of the update). dynamic=False: an agent's shapes never change,
    # and dynamo's automatic dynamic shapes would compile a second agent in the same process (tests,
    # benchmarks) with symbolic sizes, into slower kernels.
    options = {"fallback_random": True, "cpp_wrapper": True}
    return torch.compile(update, fullgraph=True, dynamic=False, options=options)
