"""BSACAgent.update with `algorithm: crossq` against an independent CrossQ step written from the paper.

CrossQ (Bhatt et al., ICLR 2024), per update:
- a' ~ pi(.|s') without gradients; ONE training-mode pass of the batch-renormalised critics over
  [s; s'] and [a; a'], so every layer's batch statistics are those of the 2B mixture; the s' half,
  detached, gives y = r + gamma (1 - d) (min_k Q_k(s', a') - alpha log pi(a'|s')); no target networks;
- the critics' TD loss sum_k mean (Q_k(s, a) - y)^2, one Adam step (betas (0.5, 0.999));
- every `policy_delay`-th update (k % delay == 0, k counted from 1): the actor's and temperature's
  step, with the critics in evaluation mode (running statistics, updated by this update's pass).

The reference here computes each critic member alone from its stored weights, with batch
normalisation written out (unbiased batch variance, eps inside the root, the renorm correction r, d
once the warm-up is over) and the running statistics as exponential averages; gradients are read back
from Adam's first moment as in tests/test_update_maths.py.
"""

import copy

import pytest
import torch

from bsn.training.agent import BSACAgent
from bsn.training.buffer import Batch
from maths_reference import entropy_weighting, record_actor_noise, reference_sample, spec_graph, train_config

torch.set_num_threads(1)

OBS_DIM, B, HIDDEN = 6, 24, 16
MOMENTUM, EPS, WARMUP, R_MAX, D_MAX = 0.2, 1e-3, 1, 3.0, 5.0
BETA1, BETA2 = 0.5, 0.999


def make_agent(spec_name: str, **train):
    graph, policy = spec_graph(spec_name)
    cfg = train_config(
        algorithm="crossq",
        critic_hidden=[HIDDEN, HIDDEN],
        batch_renorm={"momentum": MOMENTUM, "eps": EPS, "warmup_steps": WARMUP, "r_max": R_MAX, "d_max": D_MAX},
        gamma=0.9,
        **train,
    )
    torch.manual_seed(0)
    agent = BSACAgent(graph, OBS_DIM, policy, cfg)
    with torch.no_grad():  # affine weights away from (1, 0), so that using them wrongly shows
        for norm in agent.critic.norms:
            norm.scale.uniform_(0.5, 1.5)
            norm.bias.uniform_(-0.5, 0.5)
        for block in agent.actor.blocks:
            block.biases[-1].normal_(0.0, 1.0)
    return agent, policy


def make_batch(seed: int, action_dim: int) -> Batch:
    g = torch.Generator().manual_seed(seed)
    return Batch(
        torch.randn(B, OBS_DIM, generator=g),
        torch.rand(B, action_dim, generator=g) * 2 - 1,
        torch.randn(B, generator=g),
        torch.randn(B, OBS_DIM, generator=g) + 0.5,  # s' distributed unlike s: the mixture matters
        (torch.rand(B, generator=g) < 0.3).float(),
    )


def reference_norm(x, scale, bias, running_mean, running_var, steps, train):
    """Batch renormalisation of one member's [B, f] activations, from the formulas (Ioffe 2017, as
    sb3-contrib's BatchRenorm1d). Returns (output, batch mean, unbiased batch variance)."""
    if not train:
        return scale * (x - running_mean) / torch.sqrt(running_var + EPS) + bias, None, None
    mean = x.sum(0) / x.shape[0]
    var = ((x - mean) ** 2).sum(0) / (x.shape[0] - 1)
    if steps > WARMUP:
        sigma = torch.sqrt(running_var + EPS)
        r = (torch.sqrt(var + EPS) / sigma).clamp(1 / R_MAX, R_MAX).detach()
        d = ((mean - running_mean) / sigma).clamp(-D_MAX, D_MAX).detach()
        mean_used, var_used = mean - d * torch.sqrt(var) / r, var / r**2
    else:
        mean_used, var_used = mean, var
    return scale * (x - mean_used) / torch.sqrt(var_used + EPS) + bias, mean.detach(), var.detach()


def reference_q(critic, obs, action, train: bool):
    """[2, N] Q_k(s, a) member by member; in training mode also each member's per-layer batch stats."""
    qs, stats = [], []
    for k in range(2):
        x = torch.cat([obs, action], 1)
        member_stats = []
        for layer, (norm, w, b) in enumerate(zip(critic.norms, critic.weights, critic.biases, strict=True)):
            x, mean, var = reference_norm(
                x, norm.scale[k, 0], norm.bias[k, 0], norm.running_mean[k, 0], norm.running_var[k, 0],
                int(norm.steps), train,
            )  # fmt: skip
            member_stats.append((mean, var))
            x = x @ w[k] + b[k, 0]
            if layer < len(critic.weights) - 1:
                x = torch.relu(x)
        qs.append(x[:, 0])
        stats.append(member_stats)
    return torch.stack(qs), stats


def reference_critic_step(before, policy, batch, next_noise):
    """(reference gradients of the critic's parameters, its loss, the running statistics after the pass)."""
    cfg = before.cfg
    alpha = before.log_alpha.detach().exp()
    with torch.no_grad():
        a_next, lp_next, _, _ = reference_sample(before.actor, policy, batch.next_obs, next_noise)
    q_joint, stats = reference_q(
        before.critic, torch.cat([batch.obs, batch.next_obs]), torch.cat([batch.action, a_next]), train=True
    )
    q, q_next = q_joint[:, :B], q_joint[:, B:].detach()
    y = batch.reward + cfg.gamma * (1 - batch.done) * (
        torch.minimum(q_next[0], q_next[1]) - entropy_weighting(lp_next, alpha, cfg.entropy)
    )
    loss = sum(((q[k] - y) ** 2).mean() for k in range(2))
    params = dict(before.critic.named_parameters())
    grads = {f"critic.{n}": g for n, g in zip(params, torch.autograd.grad(loss, list(params.values())), strict=True)}
    running = []
    for layer, norm in enumerate(before.critic.norms):
        mean = torch.stack([stats[k][layer][0] for k in range(2)]).unsqueeze(1)
        var = torch.stack([stats[k][layer][1] for k in range(2)]).unsqueeze(1)
        running.append(
            (
                (1 - MOMENTUM) * norm.running_mean + MOMENTUM * mean,
                (1 - MOMENTUM) * norm.running_var + MOMENTUM * var,
            )
        )
    return grads, loss.item(), q.mean().item(), running


def reference_actor_step(critic_after, before, policy, batch, noise):
    """Reference gradients of the actor and log alpha against the stepped critics in evaluation mode."""
    cfg = before.cfg
    alpha = before.log_alpha.detach().exp()
    action, lp, _, _ = reference_sample(before.actor, policy, batch.obs, noise)
    q_pi, _ = reference_q(critic_after, batch.obs, action, train=False)
    a_loss = (entropy_weighting(lp, alpha, cfg.entropy) - torch.minimum(q_pi[0], q_pi[1])).mean()
    params = dict(before.actor.named_parameters())
    grads = {f"actor.{n}": g for n, g in zip(params, torch.autograd.grad(a_loss, list(params.values())), strict=True)}
    log_alpha = before.log_alpha.detach().clone().requires_grad_(True)
    target = -cfg.target_entropy_scale * before.actor.action_dim
    t_loss = -(log_alpha[0] * (lp.detach().sum(0) + target)).mean()
    (grads["log_alpha"],) = torch.autograd.grad(t_loss, log_alpha)
    return grads, a_loss.item(), t_loss.item()


def close(got, want, what, rtol=2e-4):
    err, scale = (got - want).norm().item(), want.norm().item()
    assert err <= rtol * scale + 1e-7, f"{what}: |got - want| = {err:.3g}, |want| = {scale:.3g}"


def check_adam(agent, before, name, p, g, step):
    """Adam's moments hold the reference gradient, and the parameter moved by Adam's step."""
    opt = agent.actor_opt if name.startswith("actor.") or name == "log_alpha" else agent.critic_opt
    state = opt.state[p]
    group = next(gr for gr in opt.param_groups if any(q is p for q in gr["params"]))
    assert tuple(group["betas"]) == (BETA1, BETA2)
    m_prev = before[0].get(name, torch.zeros_like(p))
    v_prev = before[1].get(name, torch.zeros_like(p))
    close(state["exp_avg"], BETA1 * m_prev + (1 - BETA1) * g, f"update {step}: gradient of {name}")
    close(state["exp_avg_sq"], BETA2 * v_prev + (1 - BETA2) * g * g, f"update {step}: squared gradient of {name}")


@pytest.mark.parametrize("spec_name", ["hopper_1p", "walker2d_5p"])
def test_crossq_updates_equal_the_reference_steps(spec_name):
    agent, policy = make_agent(spec_name)
    cfg = agent.cfg
    assert agent.critic_target is None and cfg.policy_delay == 3
    assert cfg.actor_lr == cfg.critic_lr == cfg.alpha_lr == 1e-3
    names = dict(agent.named_parameters())
    m_state = {n: torch.zeros_like(p) for n, p in names.items()}
    v_state = {n: torch.zeros_like(p) for n, p in names.items()}
    actor_steps = 0
    for k in range(1, 7):  # actor steps at updates 3 and 6; renormalised passes from update 3 on
        before = copy.deepcopy(agent)
        batch = make_batch(100 + k, agent.actor.action_dim)
        calls = record_actor_noise(agent.actor, seed=k)
        check, metrics = agent.update(batch, want_metrics=True)
        del agent.actor.forward
        due = k % 3 == 0
        roles = [(torch.equal(c.obs, batch.next_obs), c.grad) for c in calls]
        assert roles == [(True, False)] + ([(False, True)] if due else []), "a' on s' without grad, then pi on s"

        grads, q_loss, q_mean, running = reference_critic_step(before, policy, batch, calls[0].noise)
        for layer, (norm, (mean, var)) in enumerate(zip(agent.critic.norms, running, strict=True)):
            close(norm.running_mean, mean, f"update {k}: running mean of layer {layer}", rtol=1e-5)
            close(norm.running_var, var, f"update {k}: running variance of layer {layer}", rtol=1e-5)
            assert int(norm.steps) == k
        assert metrics["losses/critic"] == pytest.approx(q_loss, rel=1e-4)
        assert metrics["charts/q_mean"] == pytest.approx(q_mean, rel=1e-4, abs=1e-5)
        if due:
            actor_steps += 1
            actor_grads, a_loss, t_loss = reference_actor_step(agent.critic, before, policy, batch, calls[1].noise)
            grads.update(actor_grads)
            assert metrics["losses/actor"] == pytest.approx(a_loss, rel=1e-4, abs=1e-5)
            assert metrics["losses/temperature"] == pytest.approx(t_loss, rel=1e-4, abs=1e-5)
        for name, p in names.items():
            trained_now = name.startswith("critic.") or due
            if not trained_now:
                assert torch.equal(p, dict(before.named_parameters())[name]), f"update {k}: {name} moved"
                continue
            g = grads[name]
            check_adam(agent, (m_state, v_state), name, p, g, k)
            opt = agent.actor_opt if name.startswith("actor.") or name == "log_alpha" else agent.critic_opt
            m_state[name] = opt.state[p]["exp_avg"].clone()
            v_state[name] = opt.state[p]["exp_avg_sq"].clone()
            t = int(opt.state[p]["step"])
            assert t == (actor_steps if name.startswith("actor.") or name == "log_alpha" else k)
            step = 1e-3 / (1 - BETA1**t) * m_state[name] / (v_state[name].sqrt() / (1 - BETA2**t) ** 0.5 + 1e-8)
            close(
                p.detach(), dict(before.named_parameters())[name].detach() - step, f"update {k}: step of {name}", 1e-6
            )
    assert agent.updates == 6


def test_updates_without_an_actor_step_report_the_last_actor_step():
    agent, _ = make_agent("hopper_1p")
    batches = [make_batch(k, agent.actor.action_dim) for k in range(4)]
    _, first = agent.update(batches[0], want_metrics=True)
    assert all(first[f] != first[f] for f in ("losses/actor", "charts/log_prob")), "NaN before any actor step"
    agent.update(batches[1])
    _, third = agent.update(batches[2], want_metrics=True)
    _, fourth = agent.update(batches[3], want_metrics=True)
    assert fourth["losses/actor"] == third["losses/actor"] and fourth["charts/log_prob"] == third["charts/log_prob"]
    assert fourth["losses/critic"] != third["losses/critic"]


def test_crossq_is_refused_with_the_paper_preset_or_a_value_network():
    with pytest.raises(ValueError, match="crossq"):
        train_config(algorithm="crossq", preset="paper")
    with pytest.raises(ValueError, match="crossq"):
        train_config(algorithm="crossq", value_network=True)
    cfg = train_config(algorithm="crossq", critic_lr=3e-4, policy_delay=1)  # fields you set win
    assert (cfg.critic_lr, cfg.actor_lr, cfg.policy_delay, tuple(cfg.adam_betas)) == (3e-4, 1e-3, 1, (0.5, 0.999))
