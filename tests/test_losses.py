"""bsn.training.losses against the formulas written out here, element by element.

Stub actors and critics return fixed tensors, so each loss is checked on its own: value, and
the gradient that reaches each input (what the optimiser sees).
"""

from types import SimpleNamespace

import pytest
import torch

from bsn.training import losses
from bsn.training.buffer import Batch

torch.set_num_threads(1)

B, M = 6, 3
GAMMA, SCALE = 0.9, 2.5


def data(seed=0):
    g = torch.Generator().manual_seed(seed)
    batch = Batch(
        obs=torch.randn(B, 4, generator=g),
        action=torch.rand(B, 2, generator=g) * 2 - 1,
        reward=torch.randn(B, generator=g),
        next_obs=torch.randn(B, 4, generator=g),
        done=torch.tensor([0.0, 1.0, 0.0, 0.0, 1.0, 0.0]),
    )
    node_lp = torch.randn(M, B, generator=g)
    q = torch.randn(2, B, generator=g)
    return batch, node_lp, q, g


class StubActor:
    """Returns the given sample for any observation and remembers what it was asked."""

    def __init__(self, node_lp):
        self.node_lp = node_lp
        self.seen = []

    def __call__(self, obs):
        self.seen.append(obs)
        action = torch.full((obs.shape[0], 2), 0.25)
        return SimpleNamespace(action=action, node_log_prob=self.node_lp, log_prob=self.node_lp.sum(0))


class StubCritic:
    """Twin Q values q[k, b] (optionally depending on which observations it is given)."""

    def __init__(self, q, by_obs=None):
        self.q, self.by_obs = q, by_obs or {}
        self.seen = []

    def __call__(self, obs, action):
        self.seen.append((obs, action))
        for key, value in self.by_obs.items():
            if obs is key:
                return value
        return self.q


ALPHAS = {
    "shared": torch.tensor([0.3]),
    "per_node": torch.tensor([0.2, 0.5, 1.5]),
}


def fresh(text: str) -> str:
    """An equal string that is not the interned literal (as one read from a file would be)."""
    return "".join(list(text))


def entropy_by_hand(node_lp, alpha, aggregation):
    """E(s_b): sum_i alpha_i log pi_i(b), divided by m for 'mean'."""
    out = torch.zeros(B)
    for b in range(B):
        total = 0.0
        for i in range(M):
            a = alpha[0] if alpha.numel() == 1 else alpha[i]
            total = total + a * node_lp[i, b]
        out[b] = total / M if aggregation == "mean" else total
    return out


@pytest.mark.parametrize("aggregation", ["sum", "mean"])
@pytest.mark.parametrize("temperature", ALPHAS)
def test_entropy_term(aggregation, temperature):
    _, node_lp, _, _ = data()
    alpha = ALPHAS[temperature]
    got = losses.entropy_term(node_lp, alpha, fresh(aggregation))
    torch.testing.assert_close(got, entropy_by_hand(node_lp, alpha, aggregation))


@pytest.mark.parametrize("aggregation", ["sum", "mean"])
@pytest.mark.parametrize("temperature", ALPHAS)
def test_q_target_is_the_soft_bellman_target_on_the_next_state(aggregation, temperature):
    batch, node_lp, q_next, _ = data(1)
    alpha = ALPHAS[temperature]
    actor, critic = StubActor(node_lp), StubCritic(q_next)
    y = losses.q_target(batch, actor, critic, alpha, GAMMA, SCALE, fresh(aggregation))
    assert actor.seen[0] is batch.next_obs and critic.seen[0][0] is batch.next_obs
    assert torch.equal(critic.seen[0][1], torch.full((B, 2), 0.25))  # Q' at the sampled next action
    e = entropy_by_hand(node_lp, alpha, aggregation)
    for b in range(B):
        soft_v = min(q_next[0, b], q_next[1, b]) - e[b]
        want = SCALE * batch.reward[b] + GAMMA * (1 - batch.done[b]) * soft_v
        torch.testing.assert_close(y[b], want)
    assert not y.requires_grad


def test_q_target_does_not_bootstrap_from_terminal_states():
    batch, node_lp, q_next, _ = data(2)
    y = losses.q_target(batch, StubActor(node_lp), StubCritic(q_next * 1e3), ALPHAS["shared"], GAMMA, SCALE, "sum")
    terminal = batch.done == 1
    torch.testing.assert_close(y[terminal], SCALE * batch.reward[terminal])
    assert (y[~terminal] - SCALE * batch.reward[~terminal]).abs().min() > 1.0


def test_the_q_target_from_a_value_network_is_the_td_target_of_v_prime():
    batch, _, _, g = data(3)
    v_next = torch.randn(B, generator=g)
    seen = []

    def value_target(obs):
        seen.append(obs)
        return v_next

    y = losses.q_target_from_value(batch, value_target, GAMMA, SCALE)
    assert seen == [batch.next_obs]
    want = torch.stack([SCALE * batch.reward[b] + GAMMA * (1 - batch.done[b]) * v_next[b] for b in range(B)])
    torch.testing.assert_close(y, want)


def test_critic_loss_is_the_sum_over_twins_of_the_mean_squared_error_with_its_gradient():
    batch, _, q, g = data(4)
    q = q.clone().requires_grad_(True)
    target = torch.randn(B, generator=g)
    critic = StubCritic(q)
    loss, q_out = losses.critic_loss(critic, batch, target)
    assert critic.seen[0][0] is batch.obs and critic.seen[0][1] is batch.action and q_out is q
    want = sum(sum((q[k, b] - target[b]) ** 2 for b in range(B)) / B for k in range(2))
    torch.testing.assert_close(loss, want)
    (grad,) = torch.autograd.grad(loss, q)
    torch.testing.assert_close(grad, 2 * (q - target) / B)


@pytest.mark.parametrize("aggregation", ["sum", "mean"])
@pytest.mark.parametrize("temperature", ALPHAS)
def test_value_loss_regresses_v_on_min_q_minus_the_entropy_term(aggregation, temperature):
    batch, node_lp, q, g = data(5)
    alpha = ALPHAS[temperature]
    v = torch.randn(B, generator=g, requires_grad=True)
    seen = []

    def value(obs):
        seen.append(obs)
        return v

    actor, critic = StubActor(node_lp), StubCritic(q)
    loss = losses.value_regression(
        value, batch.obs, losses.value_target(critic, actor, batch.obs, alpha, fresh(aggregation))
    )
    assert actor.seen == [batch.obs] and seen == [batch.obs] and critic.seen[0][0] is batch.obs
    e = entropy_by_hand(node_lp, alpha, aggregation)
    target = torch.stack([min(q[0, b], q[1, b]) - e[b] for b in range(B)])
    torch.testing.assert_close(loss, ((v - target) ** 2).sum() / B)
    (grad,) = torch.autograd.grad(loss, v)
    torch.testing.assert_close(grad, 2 * (v - target).detach() / B)


@pytest.mark.parametrize("aggregation", ["sum", "mean"])
@pytest.mark.parametrize("temperature", ALPHAS)
def test_actor_loss_and_its_gradients(aggregation, temperature):
    _, node_lp, q, g = data(6)
    alpha = ALPHAS[temperature]
    node_lp = node_lp.clone().requires_grad_(True)
    q_pi = q.min(0).values.clone().requires_grad_(True)
    pi = SimpleNamespace(node_log_prob=node_lp, log_prob=node_lp.sum(0), action=None)
    loss = losses.actor_loss(pi, q_pi, alpha, fresh(aggregation))
    e = entropy_by_hand(node_lp, alpha, aggregation)
    torch.testing.assert_close(loss, sum(e[b] - q_pi[b] for b in range(B)) / B)
    d_lp, d_q = torch.autograd.grad(loss, [node_lp, q_pi])
    alphas = alpha.expand(M) if alpha.numel() == 1 else alpha
    per_node = alphas / (M if aggregation == "mean" else 1) / B
    torch.testing.assert_close(d_lp, per_node.view(M, 1).expand(M, B))
    torch.testing.assert_close(d_q, torch.full((B,), -1.0 / B))


def test_temperature_loss_shared_alpha():
    _, node_lp, _, _ = data(7)
    log_alpha = torch.tensor([0.4], requires_grad=True)
    node_lp = node_lp.clone().requires_grad_(True)
    target = torch.tensor([-3.0])
    loss = losses.temperature_loss(log_alpha, node_lp, target)
    joint = node_lp.sum(0)
    want = -sum(log_alpha[0] * (joint[b] + target[0]) for b in range(B)) / B
    torch.testing.assert_close(loss, want)
    (grad,) = torch.autograd.grad(loss, log_alpha, retain_graph=True)
    # d/d log_alpha = -(mean log pi + target): alpha grows when the entropy is below the target
    torch.testing.assert_close(grad, -(joint.mean() + target).detach().view(1))
    assert not torch.autograd.grad(loss, node_lp, allow_unused=True, materialize_grads=True)[0].any()


def test_temperature_loss_per_node():
    _, node_lp, _, _ = data(8)
    log_alpha = torch.tensor([0.1, -0.2, 0.7], requires_grad=True)
    node_lp = node_lp.clone().requires_grad_(True)
    target = torch.tensor([-1.0, -2.0, -3.0])
    loss = losses.temperature_loss(log_alpha, node_lp, target)
    want = -sum(sum(log_alpha[i] * (node_lp[i, b] + target[i]) for b in range(B)) / B for i in range(M))
    torch.testing.assert_close(loss, want)
    (grad,) = torch.autograd.grad(loss, log_alpha, retain_graph=True)
    torch.testing.assert_close(grad, -(node_lp.mean(1) + target).detach())
    assert not torch.autograd.grad(loss, node_lp, allow_unused=True, materialize_grads=True)[0].any()
