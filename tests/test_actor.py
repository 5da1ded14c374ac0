"""The factorized actor: log-probs, batching, gradients through the DAG, action bounds."""

import math

import numpy as np
import pytest
import torch
from torch.distributions import AffineTransform, Normal, TanhTransform, TransformedDistribution

import bsn
from bsn.graph.strategy import StrategyGraph, TacticNode
from bsn.policy.actor import FactorizedActor, build_actor
from bsn.robots import Actuator, RobotModel
from conftest import SPECS


def make_graph(bounds, tactics, conditioning="parents"):
    """A StrategyGraph over a synthetic robot: bounds = [(low, high)], tactics = [(name, indices, parents, hidden)]."""
    robot = RobotModel("synthetic", [Actuator(i, f"a{i}", "", "", None, lo, hi) for i, (lo, hi) in enumerate(bounds)])
    nodes = [
        TacticNode(n, tuple(ix), tuple(f"a{i}" for i in ix), tuple(p), tuple(h), "relu") for n, ix, p, h in tactics
    ]
    return StrategyGraph("synthetic", nodes, robot, conditioning)


def node_reference(actor: FactorizedActor, name: str):
    """One tactic's (mean, log_std) computed alone from its slice of the stacked weights."""
    for level in actor._groups:
        for group in level:
            if name in group.names:
                g = group.names.index(name)
                block = actor.blocks[group.block_index]
                break
        else:
            continue
        break
    node = actor.graph.node(name)
    n_cond = actor.graph.conditioning_dim(name)
    h0 = block.b_in.shape[-1]

    def forward(context, cond):
        h = context @ block.w_shared[:, g * h0 : (g + 1) * h0] + block.b_in[g]
        if n_cond:
            h = h + cond @ block.w_member[g, :n_cond]
        for w, b in zip(block.weights, block.biases, strict=True):
            h = block.act(h) @ w[g] + b[g]
        mean = h[:, : node.action_dim]
        raw = h[:, group.out_max : group.out_max + node.action_dim]
        if actor.std == "clamped":  # the authors' head: std = clamp(raw, 1e-6, 1)
            return mean, torch.log(torch.clamp(raw, min=1e-6, max=1.0))
        log_std = actor.log_std_min + 0.5 * (actor.log_std_max - actor.log_std_min) * (torch.tanh(raw) + 1)
        return mean, log_std

    return forward


def loop_forward(actor: FactorizedActor, obs, noise=None, stds=None):
    """Per-node loop in topological order: deterministic actions, or with `noise` [B, A] the sample
    mean + std * noise and each node's log-prob, by torch.distributions' change of variables in float64
    (and each node's std in `stds`, if given)."""
    context = actor._context(obs)
    actions = torch.zeros(obs.shape[0], actor.graph.action_dim)
    node_lp = {}
    for name in actor.graph.order:
        node = actor.graph.node(name)
        cond_idx = [i for p in actor.graph.conditioning_inputs(name) for i in actor.graph.node(p).action_indices]
        mean, log_std = node_reference(actor, name)(context, actions[:, cond_idx])
        idx = list(node.action_indices)
        if noise is None:
            actions[:, idx] = torch.tanh(mean)
            continue
        mean, std = mean.double(), log_std.double().exp()
        if stds is not None:
            stds[name] = std
        pre = mean + std * noise[:, idx].double()
        actions[:, idx] = torch.tanh(pre).float()
        # Cached transforms: log_prob inverts the sample it made instead of calling atanh near +-1.
        squash = TanhTransform(cache_size=1)
        scale = AffineTransform(actor.centre[idx].double(), actor.half_range[idx].double(), cache_size=1)
        dist = TransformedDistribution(Normal(mean, std), [squash, scale])
        node_lp[name] = dist.log_prob(scale(squash(pre))).sum(-1)
    return actions, node_lp


@pytest.fixture(params=[("separate", "log_std"), ("shared", "log_std"), ("separate", "clamped")])
def walker_actor(request):
    spec = bsn.load_spec(SPECS / "walker2d_5p.yaml")
    spec.policy.trunk, spec.policy.std = request.param
    torch.manual_seed(0)
    return build_actor(bsn.resolve(spec), 17, spec.policy)


def test_batched_levels_equal_a_per_node_loop(walker_actor):
    obs = torch.randn(32, 17)
    batched = walker_actor.act(obs, deterministic=True)
    with torch.no_grad():
        looped, _ = loop_forward(walker_actor, obs)
    assert torch.allclose(batched, looped, atol=1e-6)


def test_mixed_layer_sizes_and_ancestor_conditioning():
    graph = make_graph(
        [(-1, 1)] * 5,
        [("a", [0], [], (16,)), ("b", [1, 2], ["a"], (16, 16)), ("c", [3], ["a"], (8,)), ("d", [4], ["b"], (16, 16))],
        conditioning="ancestors",
    )
    assert graph.conditioning_inputs("d") == ["a", "b"]
    torch.manual_seed(1)
    actor = FactorizedActor(graph, 6)
    assert len(actor.blocks) == 4  # b and c share a level but not a shape
    obs = torch.randn(8, 6)
    with torch.no_grad():
        looped, _ = loop_forward(actor, obs)
    assert torch.allclose(actor.act(obs), looped, atol=1e-6)


def test_joint_log_prob_is_the_sum_of_node_log_probs_and_matches_a_hand_computation(walker_actor):
    torch.manual_seed(3)
    obs = torch.randn(64, 17)
    noise = torch.randn(64, walker_actor.graph.action_dim)
    out = walker_actor(obs, noise=noise)
    stds = {}
    with torch.no_grad():
        actions, ref = loop_forward(walker_actor, obs, noise=noise, stds=stds)
    assert torch.allclose(out.action, actions, atol=1e-5)
    for row, name in enumerate(walker_actor.graph.order):
        # float32 rounding of a raw std just above the clamp's floor moves log(std) by ~1e-8 / std;
        # at the floor itself (the clamp is exact) and for the log-std head it does not arise.
        near_floor = (
            1e-7 * torch.where(stds[name] > 1e-6, 1 / stds[name], 0).sum(-1) if walker_actor.std == "clamped" else 0
        )
        tolerance = 1e-4 + 1e-5 * ref[name].abs() + near_floor
        assert ((out.node_log_prob[row].double() - ref[name]).abs() <= tolerance).all(), name
    assert torch.allclose(out.log_prob.double(), sum(ref.values()), atol=1e-3, rtol=1e-5)


def test_gradients_reach_a_parent_through_its_child():
    spec = bsn.load_spec(SPECS / "hopper_3p.yaml")
    torch.manual_seed(0)
    actor = build_actor(bsn.resolve(spec), 11, spec.policy)
    out = actor(torch.randn(16, 11))
    out.action[:, 2].sum().backward()  # only the ankle's action: hip -> knee -> ankle
    hip_block = actor.blocks[actor._groups[0][0].block_index]
    assert hip_block.w_shared.grad is not None and hip_block.w_shared.grad.abs().sum() > 0


@pytest.mark.parametrize("bounds", [[(-0.4, 0.4)] * 3, [(-2.82, -0.89), (0.0, 3.0), (-1.0, 1.0)]])
def test_actions_respect_bounds_and_log_prob_includes_the_scale(bounds):
    tactics = [("a", [0, 1], [], (32,)), ("b", [2], ["a"], (32,))]
    torch.manual_seed(0)
    scaled = FactorizedActor(make_graph(bounds, tactics), 4, hidden=(32,))
    torch.manual_seed(0)
    unit = FactorizedActor(make_graph([(-1, 1)] * 3, tactics), 4, hidden=(32,))
    obs = torch.randn(256, 4)
    torch.manual_seed(5)
    out_scaled = scaled(obs)
    torch.manual_seed(5)
    out_unit = unit(obs)
    env = scaled.to_env(out_scaled.action)
    low, high = torch.tensor([b[0] for b in bounds]), torch.tensor([b[1] for b in bounds])
    assert bool(((env >= low) & (env <= high)).all())
    assert torch.allclose(scaled.to_env(torch.zeros(1, 3))[0], (low + high) / 2)
    log_half = float(sum(math.log((hi - lo) / 2) for lo, hi in bounds))
    assert torch.allclose(out_unit.log_prob - out_scaled.log_prob, torch.full((256,), log_half), atol=1e-4)


def test_one_node_graph_is_sac_actor():
    graph = make_graph([(-1, 1)] * 3, [("body", [0, 1, 2], [], (64, 64))])
    actor = FactorizedActor(graph, 5, hidden=(64, 64))
    assert len(actor.blocks) == 1 and actor.blocks[0].n == 1 and actor.blocks[0].member_in == 0
    out = actor(torch.randn(10, 5))
    assert out.node_log_prob.shape == (1, 10)


def test_unbounded_actuators_are_refused():
    graph = make_graph([(-np.inf, np.inf)], [("a", [0], [], (8,))])
    with pytest.raises(ValueError, match="finite bounds"):
        FactorizedActor(graph, 3)


def test_compiled_sampling_equals_eager_with_padded_groups():
    # b and c share a level and a shape but not their widths: c's conditioning input has two parents'
    # actions to b's one and b outputs two actions to c's one, so both are padded. Compiled, the action
    # vector is a list of columns with fixed indices (actor._Actions); eagerly, index tensors.
    graph = make_graph(
        [(-1, 1), (-2, 0.5), (-1, 1), (0, 3), (-1, 1), (-1, 1)],
        [
            ("a", [0], [], (16,)),
            ("e", [5], [], (16,)),
            ("b", [1, 2], ["a"], (16,)),
            ("c", [3], ["a", "e"], (16,)),
            ("d", [4], ["b"], (16,)),
        ],
    )
    torch.manual_seed(2)
    actor = FactorizedActor(graph, 6)
    group = next(g for level in actor._groups for g in level if "b" in g.names)
    assert group.names == ["b", "c"] and group.cond_index.shape == (2, 2) and group.out_max == 2
    obs, noise = torch.randn(16, 6), torch.randn(16, 6)
    compiled = torch.compile(lambda o, n: actor(o, noise=n), fullgraph=True, dynamic=False)
    with torch.no_grad():
        eager, fast = actor(obs, noise=noise), compiled(obs, noise)
        looped, _ = loop_forward(actor, obs)
        means = torch.compile(lambda o: actor._run(o, True, False)[0], fullgraph=True)(obs)
    for a, b in zip(eager, fast, strict=True):
        assert torch.allclose(a, b, atol=1e-5)
    assert torch.allclose(means, looped, atol=1e-5)
