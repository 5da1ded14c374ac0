"""BSACAgent.update against an independent SAC/BSAC step written from the paper's formulas.

For each setting (one-node SAC, sum/mean entropy, shared/per-node temperature, fixed alpha, the
paper preset with its V network and reward scale, the shared trunk, padded groups) two updates
run on the agent. Before each, the actor's sampling calls are made to use recorded noise; after
each, the test recomputes everything from the state before it with maths_reference (each tactic
alone from its weights, torch.distributions for the densities, every network member by member)
and checks:

- each parameter's gradient, read back from Adam's first moment (m_t = b1 m_{t-1} + (1 - b1) g_t;
  the optimiser state lives in the torch.optim.Adam objects, whatever computes the update) and
  second moment, against the reference losses' autograd gradients;
- the step itself: each parameter moved by Adam's formula with its own learning rate;
- the Polyak-averaged targets, and the reported losses and statistics.

The update must sample in the order critic target (on s'), or V target (on s, no grad), then the
actor loss (on s, with grad): the recorded calls are matched to their role by those facts.
"""

import copy

import pytest
import torch

from bsn.training.agent import BSACAgent
from bsn.training.buffer import Batch
from maths_reference import (
    entropy_weighting,
    q_values,
    record_actor_noise,
    reference_sample,
    spec_graph,
    train_config,
    v_value,
)

torch.set_num_threads(1)

OBS_DIM, B = 10, 32
LR = {"critic_lr": 2e-3, "actor_lr": 1e-3, "alpha_lr": 5e-2}

CASES = {
    # spec, trunk, train settings
    "hopper_1p-sac": ("hopper_1p", "separate", {}),
    "hopper_3p-sum-shared": (
        "hopper_3p",
        "separate",
        {"gamma": 0.9, "reward_scale": 1.5, "tau": 0.05, "target_entropy_scale": 0.5, "init_alpha": 0.6},
    ),
    "walker2d_5p-mean-shared": ("walker2d_5p", "separate", {"entropy": "mean", "init_alpha": 0.6}),
    "walker2d_5p-sum-per_node": ("walker2d_5p", "separate", {"temperature": "per_node"}),
    "humanoid_5p-mean-per_node": ("humanoid_5p", "separate", {"entropy": "mean", "temperature": "per_node"}),
    "walker2d_5p-shared_trunk": ("walker2d_5p", "shared", {"init_alpha": 0.4}),
    "hopper_3p-fixed_alpha": ("hopper_3p", "separate", {"alpha": 0.3}),
    "hopper_3p-paper": ("hopper_3p", "separate", {"preset": "paper", "tau": 0.05}),
    "walker2d_5p-paper-auto_per_node": (
        "walker2d_5p",
        "separate",
        {"preset": "paper", "alpha": "auto", "temperature": "per_node", "reward_scale": 3.0},
    ),
    # the authors' actor head (std clamped to [1e-6, 1]) in both update orders
    "hopper_3p-paper-clamped_std": ("hopper_3p", "separate", {"preset": "paper"}, {"std": "clamped"}),
}


def make_agent(spec_name, trunk, train, policy_fields=None):
    graph, policy = spec_graph(spec_name, trunk=trunk)
    policy = policy.model_copy(update=policy_fields or {})  # never change a spec other tests share
    cfg = train_config(critic_hidden=[16, 16], **LR, **train)
    torch.manual_seed(0)
    agent = BSACAgent(graph, OBS_DIM, policy, cfg)
    # twin Q(s, a) and one V(s), each with the critic's hidden sizes
    widths = [(OBS_DIM + graph.action_dim, 16), (16, 16), (16, 1)]
    for net, n in ((agent.critic.net, 2), (agent.value.net if agent.value else None, 1)):
        if net is not None:
            shapes = [(net.w_shared.shape[0], net.b_in.shape[-1])] + [tuple(w.shape[1:]) for w in net.weights]
            assert net.n == n and shapes == (widths if n == 2 else [(OBS_DIM, 16), *widths[1:]])
    with torch.no_grad():
        # Targets that differ from the online networks, so that reading one for the other shows.
        for target in (agent.critic_target, agent.value_target):
            for p in target.parameters() if target is not None else []:
                p.add_(0.1 * torch.randn_like(p))
        if agent.log_alpha.numel() > 1:  # distinct temperatures per tactic
            agent.log_alpha.copy_(torch.linspace(-1.0, 0.5, agent.log_alpha.numel()))
        for block in agent.actor.blocks:  # log-stds spread over their range, not all near the centre
            if policy.std == "clamped":  # stds spread over (0, 1), inside the clamp
                block.biases[-1].uniform_(0.05, 0.95)
            else:
                block.biases[-1].normal_(0.0, 1.0)
    return agent, policy


def make_batch(seed, action_dim):
    g = torch.Generator().manual_seed(seed)
    return Batch(
        torch.randn(B, OBS_DIM, generator=g),
        torch.rand(B, action_dim, generator=g) * 2 - 1,
        torch.randn(B, generator=g),
        torch.randn(B, OBS_DIM, generator=g),
        (torch.rand(B, generator=g) < 0.3).float(),
    )


def close(got, want, what, rtol=2e-4):
    """Relative agreement of whole tensors (norms), robust to float32 rounding in sums."""
    err, scale = (got - want).norm().item(), want.norm().item()
    assert err <= rtol * scale + 1e-7, f"{what}: |got - want| = {err:.3g}, |want| = {scale:.3g}"


def reference_step(before: BSACAgent, policy, batch, calls, critic_after):
    """The losses of one update from the formulas, on the networks of `before`.

    Returns ({parameter name: reference gradient}, {metric: value}). `critic_after` is the critic
    after its own step, which the actor loss must read (it is checked separately), unless the
    update order is the authors' (`actor_first`): then the actor reads the critic before its step."""
    cfg = before.cfg
    m = len(before.actor.graph)
    alpha = before.log_alpha.detach().exp()
    by_role = {}
    for call in calls:
        if torch.equal(call.obs, batch.next_obs) and not call.grad:
            by_role.setdefault("next", []).append(call.noise)
        elif torch.equal(call.obs, batch.obs):
            by_role.setdefault("actor" if call.grad else "value", []).append(call.noise)
        else:
            raise AssertionError("the actor sampled observations that are neither s nor s'")
    expected_roles = {"actor": 1, "value": 1} if cfg.value_network else {"actor": 1, "next": 1}
    assert {k: len(v) for k, v in by_role.items()} == expected_roles

    grads, metrics = {}, {}
    # Critic target: SAC v2 y = scale r + gamma (1 - d) (min_k Q'_k(s', a') - E(s')), a' ~ pi(.|s');
    # SAC v1 / the paper: y = scale r + gamma (1 - d) V'(s').
    with torch.no_grad():
        if cfg.value_network:
            next_value = v_value(before.value_target, batch.next_obs)
        else:
            a_next, lp_next, _, _ = reference_sample(before.actor, policy, batch.next_obs, by_role["next"][0])
            q_next = q_values(before.critic_target, batch.next_obs, a_next)
            next_value = torch.minimum(q_next[0], q_next[1]) - entropy_weighting(lp_next, alpha, cfg.entropy)
        y = cfg.reward_scale * batch.reward + cfg.gamma * (1.0 - batch.done) * next_value
    q = q_values(before.critic, batch.obs, batch.action)
    q_loss = sum(((q[k] - y) ** 2).mean() for k in range(2))
    critic_params = dict(before.critic.named_parameters())
    for (name, _), g in zip(
        critic_params.items(), torch.autograd.grad(q_loss, list(critic_params.values())), strict=True
    ):
        grads[f"critic.{name}"] = g
    metrics["losses/critic"], metrics["charts/q_mean"] = q_loss.item(), q.mean().item()
    v_loss = 0.0
    if cfg.value_network:
        # V(s) regresses on min_k Q_k(s, a) - E(s), a ~ pi(.|s), with the critic before its step.
        with torch.no_grad():
            a_v, lp_v, _, _ = reference_sample(before.actor, policy, batch.obs, by_role["value"][0])
            q_v = q_values(before.critic, batch.obs, a_v)
            v_target = torch.minimum(q_v[0], q_v[1]) - entropy_weighting(lp_v, alpha, cfg.entropy)
        v_loss = ((v_value(before.value, batch.obs) - v_target) ** 2).mean()
        value_params = dict(before.value.named_parameters())
        for (name, _), g in zip(
            value_params.items(), torch.autograd.grad(v_loss, list(value_params.values())), strict=True
        ):
            grads[f"value.{name}"] = g
        metrics["losses/value"] = v_loss = v_loss.item()
    # Actor: E_s[E(s) - min_k Q_k(s, a)], a reparameterised through every tactic, alpha a constant.
    action, lp, _, _ = reference_sample(before.actor, policy, batch.obs, by_role["actor"][0])
    q_pi = q_values(critic_after if cfg.update_order == "critics_first" else before.critic, batch.obs, action)
    a_loss = (entropy_weighting(lp, alpha, cfg.entropy) - torch.minimum(q_pi[0], q_pi[1])).mean()
    actor_params = dict(before.actor.named_parameters())
    for (name, _), g in zip(
        actor_params.items(), torch.autograd.grad(a_loss, list(actor_params.values())), strict=True
    ):
        grads[f"actor.{name}"] = g
    metrics["losses/actor"] = a_loss.item()
    metrics["charts/log_prob"] = lp.sum(0).mean().item()
    # Temperature: J(alpha) = E[-log alpha (log pi + H_target)], shared over the joint log pi or
    # per tactic over its own, with H_target = -scale * (number of actuators it covers).
    dims = torch.tensor([float(n.action_dim) for n in before.actor.graph.nodes])
    per_node = cfg.temperature == "per_node"
    target_entropy = -cfg.target_entropy_scale * (dims if per_node else dims.sum().view(1))
    t_loss = 0.0
    if cfg.alpha == "auto":
        lp_t = lp.detach() if per_node else lp.detach().sum(0, keepdim=True)
        log_alpha = before.log_alpha.detach().clone().requires_grad_(True)
        terms = [-(log_alpha[i] * (lp_t[i] + target_entropy[i])).mean() for i in range(log_alpha.numel())]
        t_loss = sum(terms)
        (grads["log_alpha"],) = torch.autograd.grad(t_loss, log_alpha)
        t_loss = t_loss.item()
    metrics["losses/temperature"] = t_loss
    metrics["check"] = metrics["losses/critic"] + v_loss + metrics["losses/actor"] + t_loss
    for i, name in enumerate(before.actor.graph.order):
        metrics[f"tactic/{name}/log_prob"] = lp[i].mean().item()
        metrics[f"tactic/{name}/entropy"] = -lp[i].mean().item()
    assert len(lp) == m
    return grads, metrics, target_entropy


def optimiser_of(agent, name):
    if name.startswith("actor.") or name == "log_alpha":
        return agent.actor_opt
    return agent.critic_opt


def lr_of(cfg, name):
    if name == "log_alpha":
        return cfg.alpha_lr
    return cfg.actor_lr if name.startswith("actor.") else cfg.critic_lr


@pytest.mark.parametrize("case", CASES)
def test_update_equals_the_reference_step(case):
    spec_name, trunk, train, *policy_fields = CASES[case]
    agent, policy = make_agent(spec_name, trunk, train, *policy_fields)
    cfg = agent.cfg
    params = {k: v for k, v in agent.named_parameters() if v.requires_grad}
    assert ("log_alpha" in params) == (cfg.alpha == "auto")
    moments = {name: (torch.zeros_like(p), torch.zeros_like(p)) for name, p in params.items()}
    for t in (1, 2):
        before = copy.deepcopy(agent)
        batch = make_batch(10 + t, agent.actor.action_dim)
        calls = record_actor_noise(agent.actor, seed=t)
        check, metrics = agent.update(batch, want_metrics=True)
        del agent.actor.forward
        grads, want, target_entropy = reference_step(before, policy, batch, calls, agent.critic)
        torch.testing.assert_close(agent.target_entropy, target_entropy)

        assert set(grads) == set(params), "every trained parameter has a reference gradient"
        old = dict(before.named_parameters())
        for name, p in params.items():
            opt = optimiser_of(agent, name)
            state = opt.state[p]
            (beta1, beta2), eps = opt.param_groups[0]["betas"], opt.param_groups[0]["eps"]
            m_prev, v_prev = moments[name]
            g = grads[name]
            close(state["exp_avg"], beta1 * m_prev + (1 - beta1) * g, f"step {t}: gradient of {name}")
            close(state["exp_avg_sq"], beta2 * v_prev + (1 - beta2) * g * g, f"step {t}: squared gradient of {name}")
            assert float(state["step"]) == t
            # Adam's step with this parameter's learning rate, from the moments it holds.
            lr = lr_of(cfg, name)
            m_t, v_t = state["exp_avg"], state["exp_avg_sq"]
            step = lr / (1 - beta1**t) * m_t / (v_t.sqrt() / (1 - beta2**t) ** 0.5 + eps)
            close(p.detach(), old[name].detach() - step, f"step {t}: Adam step of {name}", rtol=1e-6)
            moments[name] = (m_t.clone(), v_t.clone())
        if cfg.alpha != "auto":
            assert torch.equal(agent.log_alpha, before.log_alpha)
            torch.testing.assert_close(agent.alpha, torch.tensor([float(cfg.alpha)]))

        # Polyak averaging of the target the update bootstraps from: theta' <- (1 - tau) theta' + tau theta.
        online, target = (agent.value, "value_target") if cfg.value_network else (agent.critic, "critic_target")
        for (name, p_target), p_online, p_old in zip(
            getattr(agent, target).named_parameters(),
            online.parameters(),
            getattr(before, target).parameters(),
            strict=True,
        ):
            close(p_target, (1 - cfg.tau) * p_old + cfg.tau * p_online, f"step {t}: {target}.{name}", rtol=1e-6)

        # What the update reports.
        alpha_after = agent.log_alpha.detach().exp().expand(len(agent.actor.graph))
        want["charts/alpha"] = alpha_after.mean().item()
        for i, name in enumerate(agent.actor.graph.order):
            want[f"tactic/{name}/alpha"] = alpha_after[i].item()
        got = {**metrics, "check": check.item()}
        assert set(want) - {"check"} == set(metrics)
        for key, value in want.items():
            assert got[key] == pytest.approx(value, rel=1e-4, abs=1e-5), key


def test_float32_updates_are_exact_and_bfloat16_really_rounds():
    """precision: float32 (the default) computes the brute force's values to float32 rounding; bfloat16
    runs the wide (64+) layers in bf16, so it is off by more than that, within bf16's resolution."""
    graph, policy = spec_graph("walker2d_5p", hidden=(64, 64))
    g = torch.Generator().manual_seed(21)
    obs, eps = torch.randn(64, OBS_DIM, generator=g), torch.randn(64, graph.action_dim, generator=g)
    errors = {}
    for precision in ("float32", "bfloat16"):
        torch.manual_seed(0)
        agent = BSACAgent(graph, OBS_DIM, policy, train_config(critic_hidden=[64, 64], precision=precision))
        out = agent.actor(obs, noise=eps)
        _, node_lp, _, _ = reference_sample(agent.actor, policy, obs, eps)
        q, q_ref = agent.critic(obs, out.action), q_values(agent.critic, obs, out.action)
        errors[precision] = max((out.node_log_prob - node_lp).abs().max().item(), (q - q_ref).abs().max().item())
    assert errors["float32"] < 1e-4 < errors["bfloat16"] < 0.2, errors
