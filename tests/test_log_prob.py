"""The actor's sample, log-densities and their gradients against a per-tactic brute force.

The reference (maths_reference.reference_sample) runs each tactic alone from its stored weights in
topological order and builds its density from torch.distributions (Normal, TanhTransform) and the
log of the action scale, so a wrong term in bsn's batched, padded computation shows up here.
"""

import math
from types import SimpleNamespace

import pytest
import torch
from torch import nn
from torch.distributions import Normal

from bsn.policy.actor import FactorizedActor, build_actor
from maths_reference import make_graph, reference_sample, spec_graph, tactic_slots

torch.set_num_threads(1)

# Actuator bounds: asymmetric and not +-1, so the scale and centre terms matter.
ODD_BOUNDS = [(-1.0, 1.0), (-2.0, 0.5), (-0.4, 0.4), (0.0, 3.0), (-1.0, 2.0), (-0.3, 0.9)]

SYNTHETIC = {
    # b and c share a level and a layer shape: b has one parent's action and outputs two, c has two
    # parents' (a, e) and outputs one, so both the conditioning input and the output are padded.
    "padded": (
        [
            ("a", [0], [], (16,)),
            ("e", [5], [], (16,)),
            ("b", [1, 2], ["a"], (16,)),
            ("c", [3], ["a", "e"], (16,)),
            ("d", [4], ["b"], (16,)),
        ],
        "parents",
    ),
    # mixed layer sizes and activations within a level (c: tanh, its own block; the actor's own
    # activation argument stays relu), conditioning on all ancestors
    "ancestors": (
        [
            ("a", [0, 1], [], (16,)),
            ("b", [2], ["a"], (16, 16)),
            ("c", [3, 4], ["a"], (8,), "tanh"),
            ("d", [5], ["b"], (16, 16)),
        ],
        "ancestors",
    ),
}


def synthetic_actor(case: str, log_std=(-5.0, 2.0), trunk="separate"):
    tactics, conditioning = SYNTHETIC[case]
    graph = make_graph(ODD_BOUNDS, tactics, conditioning)
    policy = SimpleNamespace(
        trunk=trunk,
        activation="relu",
        hidden=(16, 12),
        head_hidden=(8,),
        log_std_min=log_std[0],
        log_std_max=log_std[1],
    )
    torch.manual_seed(4)
    actor = FactorizedActor(
        graph,
        7,
        trunk="".join(trunk),  # not an interned literal
        hidden=policy.hidden,
        head_hidden=policy.head_hidden,
        log_std_min=log_std[0],
        log_std_max=log_std[1],
    )
    return actor, policy


def spec_actor(name: str, trunk: str = "separate", obs_dim: int = 9, hidden=(16, 16)):
    graph, policy = spec_graph(name, hidden=hidden, trunk=trunk)
    torch.manual_seed(3)
    actor = build_actor(graph, obs_dim, policy)
    # Random log-std heads and biases: at init the outputs sit near 0; spread them over the clamp range.
    with torch.no_grad():
        for block in actor.blocks:
            block.biases[-1].normal_(0.0, 1.0)
    return actor, policy


ACTORS = {
    "hopper_3p": lambda: spec_actor("hopper_3p"),
    "walker2d_5p": lambda: spec_actor("walker2d_5p"),
    "humanoid_5p": lambda: spec_actor("humanoid_5p"),  # padded outputs: legs 4 wide, arms 3, one block
    "humanoid_5p-shared": lambda: spec_actor("humanoid_5p", trunk="shared"),
    # a shared encoder whose feature width differs from its first layer's
    "walker2d_5p-shared-uneven": lambda: spec_actor("walker2d_5p", trunk="shared", hidden=(16, 12, 10)),
    "hopper_1p": lambda: spec_actor("hopper_1p"),
    "padded": lambda: synthetic_actor("padded"),
    "ancestors": lambda: synthetic_actor("ancestors", log_std=(-3.0, 0.5)),
    # shared trunk: every head uses the actor's activation (relu), whatever a tactic's own says (c: tanh)
    "ancestors-shared": lambda: synthetic_actor("ancestors", trunk="shared"),
}


def test_humanoid_5p_really_has_a_padded_group():
    actor, _ = spec_actor("humanoid_5p")
    limbs = actor.blocks[1]
    assert limbs.n == 4 and limbs.out == 2 * 4  # two 4-wide legs and two 3-wide arms in one block


@pytest.mark.parametrize("case", ACTORS)
def test_sample_and_node_log_probs_equal_the_per_tactic_brute_force(case):
    actor, policy = ACTORS[case]()
    g = torch.Generator().manual_seed(11)
    obs = torch.randn(48, actor.obs_dim, generator=g)
    eps = torch.randn(48, actor.action_dim, generator=g)
    out = actor(obs, noise=eps)
    action, node_lp, means, _ = reference_sample(actor, policy, obs, eps)
    torch.testing.assert_close(out.action, action, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(out.node_log_prob, node_lp, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(out.log_prob, node_lp.sum(0), rtol=1e-4, atol=1e-4)
    # Deterministic acting: tanh of the means, in env units through centre + half_range * u.
    torch.testing.assert_close(actor.act(obs, deterministic=True), reference_sample(actor, policy, obs, eps, True)[0])
    low = actor.centre - actor.half_range
    torch.testing.assert_close(actor.to_env(action), low + actor.half_range * (action + 1))


@pytest.mark.parametrize("case", ACTORS)
def test_gradients_of_log_probs_and_actions_equal_the_brute_force(case):
    """d/dtheta of a random combination of every tactic's log-prob and every action, for each weight."""
    actor, policy = ACTORS[case]()
    g = torch.Generator().manual_seed(12)
    obs = torch.randn(32, actor.obs_dim, generator=g)
    eps = torch.randn(32, actor.action_dim, generator=g)
    w_lp = torch.randn(len(actor.graph), 32, generator=g)
    w_act = torch.randn(32, actor.action_dim, generator=g)
    params = list(actor.parameters())

    def objective(action, node_lp):
        return (w_lp * node_lp).sum() + (w_act * action).sum()

    out = actor(obs, noise=eps)
    got = torch.autograd.grad(objective(out.action, out.node_log_prob), params)
    action, node_lp, _, _ = reference_sample(actor, policy, obs, eps)
    want = torch.autograd.grad(objective(action, node_lp), params)
    for (name, _), a, b in zip(actor.named_parameters(), got, want, strict=True):
        assert b.abs().sum() > 0 or name.endswith("w_member"), name
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-4 * (1 + b.abs().max().item()), msg=name)


@pytest.mark.parametrize("case", ["humanoid_5p", "padded", "walker2d_5p"])
def test_the_sampler_draws_standard_normal_noise_and_scores_what_it_drew(case):
    """Without given noise (training's path), each action is tanh(mean + std * eps) with eps ~ N(0, 1)
    independent across actuators and samples, and node_log_prob is the density of that action."""
    actor, policy = ACTORS[case]()
    with torch.no_grad():  # narrow the log-stds so that tanh stays invertible in float64
        for block in actor.blocks:
            block.biases[-1].clamp_(-1.5, 0.0)
    g = torch.Generator().manual_seed(13)
    obs = torch.randn(4, actor.obs_dim, generator=g).repeat_interleave(1024, 0)
    torch.manual_seed(0)
    out = actor(obs)
    with torch.no_grad():
        x = torch.atanh(out.action.double().clamp(-1 + 1e-7, 1 - 1e-7)).float()
        # Recover eps = (x - mean) / std level by level: a tactic's mean depends on its parents'
        # sampled actions, which are right once their own eps is (after `depth` passes, all are).
        eps = torch.zeros_like(out.action)
        for _ in range(actor.graph.depth):
            _, _, means, log_stds = reference_sample(actor, policy, obs, eps)
            eps = (x - means) / log_stds.exp()
        action, node_lp, _, _ = reference_sample(actor, policy, obs, eps)
    ok = out.action.abs().max(1).values < 0.999  # where atanh is well conditioned
    assert ok.float().mean() > 0.9
    torch.testing.assert_close(action[ok], out.action[ok], rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(node_lp[:, ok], out.node_log_prob[:, ok], rtol=1e-3, atol=1e-3)
    e = eps[ok]
    assert e.mean(0).abs().max() < 0.1 and (e.std(0) - 1).abs().max() < 0.1
    corr = torch.corrcoef(e.T) - torch.eye(e.shape[1])
    assert corr.abs().max() < 0.1  # independent across actuators (no shared draw)
    # act(deterministic=False) samples the same way: its spread is the policy's, not zero
    torch.manual_seed(0)
    sampled = actor.act(obs, deterministic=False)
    assert (sampled - actor.act(obs, deterministic=True)).std() > 0.05


def test_log_prob_of_a_wide_pre_tanh_value_is_finite_and_right():
    """The tanh correction must stay exact where 1 - tanh(x)^2 underflows in float32 (|x| ~ 10)."""
    graph = make_graph([(-1.0, 1.0)], [("a", [0], [], (8,))])
    torch.manual_seed(0)
    actor = FactorizedActor(graph, 3, hidden=(8,), log_std_min=-5.0, log_std_max=2.0)
    with torch.no_grad():
        for p in actor.parameters():
            p.zero_()
        actor.blocks[0].biases[-1][0, 0, 1] = 20.0  # raw log-std -> tanh ~ 1: std = e^2
    obs = torch.zeros(3, 3)
    eps = torch.tensor([[1.5], [-2.0], [4.0]])
    lp = actor(obs, noise=eps).log_prob
    x = (math.exp(2.0) * eps[:, 0]).double()
    # log N(x; 0, e^2) - log(1 - tanh(x)^2), with log(1 - tanh^2) = 2 (log 2 - |x| - log(1 + e^{-2|x|}))
    want = -0.5 * (x / math.exp(2.0)) ** 2 - 2.0 - 0.5 * math.log(2 * math.pi)
    want = want - 2 * (math.log(2) - x.abs() - torch.log1p(torch.exp(-2 * x.abs())))
    assert torch.isfinite(lp).all()
    torch.testing.assert_close(lp.double(), want, rtol=1e-5, atol=1e-4)


class PlainSACActor(nn.Module):
    """CleanRL-style SAC actor: two hidden layers, a mean head and a log-std head squashed into
    [log_std_min, log_std_max] with tanh; a = tanh(mean + std * eps) * scale + bias."""

    def __init__(self, obs_dim, action_dim, hidden, low, high, log_std_min=-5.0, log_std_max=2.0):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(obs_dim, hidden), nn.Linear(hidden, hidden)
        self.fc_mean, self.fc_logstd = nn.Linear(hidden, action_dim), nn.Linear(hidden, action_dim)
        self.register_buffer("scale", (high - low) / 2)
        self.register_buffer("bias", (high + low) / 2)
        self.log_std_min, self.log_std_max = log_std_min, log_std_max

    def forward(self, obs, eps):
        h = torch.relu(self.fc2(torch.relu(self.fc1(obs))))
        mean, log_std = self.fc_mean(h), torch.tanh(self.fc_logstd(h))
        log_std = self.log_std_min + 0.5 * (self.log_std_max - self.log_std_min) * (log_std + 1)
        std = log_std.exp()
        x = mean + std * eps
        y = torch.tanh(x)
        action = y * self.scale + self.bias
        # the exact change of variables (CleanRL adds 1e-6 inside the log), in float64 where
        # 1 - tanh(x)^2 does not underflow
        log_det = torch.log(self.scale * (1 - torch.tanh(x.double()).pow(2))).float()
        log_prob = Normal(mean, std).log_prob(x) - log_det
        return action, log_prob.sum(1), torch.tanh(mean) * self.scale + self.bias


def test_one_node_graph_equals_a_plain_sac_actor_with_the_same_weights():
    bounds = [(-0.4, 0.4), (-1.0, 2.0), (0.0, 1.0)]
    graph = make_graph(bounds, [("body", [0, 1, 2], [], (24, 24))])
    torch.manual_seed(5)
    bsn_actor = FactorizedActor(graph, 5, hidden=(24, 24))
    low, high = torch.tensor([b[0] for b in bounds]), torch.tensor([b[1] for b in bounds])
    sac = PlainSACActor(5, 3, 24, low, high)
    block = bsn_actor.blocks[0]
    with torch.no_grad():  # copy the weights: nn.Linear stores [out, in]
        sac.fc1.weight.copy_(block.w_shared.T)
        sac.fc1.bias.copy_(block.b_in[0, 0])
        sac.fc2.weight.copy_(block.weights[0][0].T)
        sac.fc2.bias.copy_(block.biases[0][0, 0])
        sac.fc_mean.weight.copy_(block.weights[1][0, :, :3].T)
        sac.fc_mean.bias.copy_(block.biases[1][0, 0, :3])
        sac.fc_logstd.weight.copy_(block.weights[1][0, :, 3:].T)
        sac.fc_logstd.bias.copy_(block.biases[1][0, 0, 3:] + 1.0)  # spread the log-stds
        block.biases[1][0, 0, 3:] += 1.0
    g = torch.Generator().manual_seed(6)
    obs, eps = torch.randn(64, 5, generator=g), torch.randn(64, 3, generator=g)
    out = bsn_actor(obs, noise=eps)
    action, log_prob, mean_action = sac(obs, eps)
    torch.testing.assert_close(bsn_actor.to_env(out.action), action, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(out.log_prob, log_prob, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(out.node_log_prob[0], log_prob, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(bsn_actor.to_env(bsn_actor.act(obs)), mean_action, rtol=1e-5, atol=1e-6)
    # and the same gradients: the SAC actor loss alpha * log pi - Q(s, a) with a fixed linear Q
    q_w = torch.randn(3, generator=g)
    grads_bsn = torch.autograd.grad((0.2 * out.log_prob - bsn_actor.to_env(out.action) @ q_w).mean(), block.w_shared)
    grads_sac = torch.autograd.grad((0.2 * log_prob - action @ q_w).mean(), sac.fc1.weight)
    torch.testing.assert_close(grads_bsn[0], grads_sac[0].T, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("bounds", [(0.5, 0.5), (1.0, -1.0)], ids=["empty", "inverted"])
def test_an_actuator_without_a_positive_range_is_refused(bounds):
    """high <= low would make log(half_range) -inf or NaN: refused like unbounded actuators."""
    with pytest.raises(ValueError, match="high > low"):
        FactorizedActor(make_graph([(-1.0, 1.0), bounds], [("a", [0, 1], [], (8,))]), 3)


def test_each_tactic_is_initialised_like_an_nn_linear_with_its_own_fan_in():
    """U(-1/sqrt(fan_in), 1/sqrt(fan_in)) with fan_in = observation + that tactic's conditioning inputs
    (not the padded width): c in the 'padded' graph reads 2 parents' actions, b one, both in one block."""
    actor, _ = synthetic_actor("padded")
    slots = tactic_slots(actor.graph, "separate")
    assert slots["b"].block == slots["c"].block and (slots["b"].member, slots["c"].member) == (0, 1)
    block = actor.blocks[slots["b"].block]
    h0 = block.b_in.shape[-1]
    for k, n_cond in enumerate([1, 2]):  # b, c
        bound = 1.0 / math.sqrt(actor.obs_dim + n_cond)
        first = torch.cat([block.w_shared[:, k * h0 : (k + 1) * h0].flatten(), block.w_member[k, :n_cond].flatten()])
        assert first.abs().max() <= bound and first.abs().max() > 0.9 * bound
