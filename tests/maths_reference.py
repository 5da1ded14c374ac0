"""Independent reference maths for the tests: each tactic on its own, written from the formulas.

Nothing here calls bsn.training.losses or the actor's forward pass. What it reads from bsn is the
stored weights (the EnsembleMLP layout that checkpoints and codegen rely on: member k of a block
owns columns k*h:(k+1)*h of `w_shared`, rows [:cond] of `w_member[k]` and slice k of every later
layer; a tactic block's output is [mean (out_max) | raw log-std (out_max)]) and the graph.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import torch
from torch.distributions import Normal, TanhTransform

import bsn
from bsn.graph.strategy import StrategyGraph, TacticNode
from bsn.robots import Actuator, RobotModel
from bsn.spec.models import TrainConfig
from conftest import SPECS

ACT = {"relu": torch.relu, "tanh": torch.tanh}


def make_graph(bounds, tactics, conditioning="parents"):
    """A StrategyGraph over a synthetic robot: bounds = [(low, high)], tactics = [(name, indices, parents,
    hidden[, activation])] (activation relu unless given)."""
    robot = RobotModel("synthetic", [Actuator(i, f"a{i}", "", "", None, lo, hi) for i, (lo, hi) in enumerate(bounds)])
    nodes = [
        TacticNode(n, tuple(ix), tuple(f"a{i}" for i in ix), tuple(p), tuple(h), act[0] if act else "relu")
        for n, ix, p, h, *act in tactics
    ]
    return StrategyGraph("synthetic", nodes, robot, conditioning)


_GRAPHS: dict = {}


def spec_graph(name: str, hidden=(16, 16), trunk: str = "separate", head_hidden=(8,), conditioning="parents"):
    """(graph, policy settings) of a shipped spec with small networks (resolved once per settings)."""
    key = (name, tuple(hidden), trunk, tuple(head_hidden), conditioning)
    if key not in _GRAPHS:
        spec = bsn.load_spec(SPECS / f"{name}.yaml")
        spec.policy.hidden = list(hidden)
        spec.policy.trunk = "".join(trunk)  # a fresh string, as parsed from YAML (not an interned literal)
        spec.policy.head_hidden = list(head_hidden)
        spec.policy.conditioning = conditioning
        _GRAPHS[key] = (bsn.resolve(spec), spec.policy)
    return _GRAPHS[key]


def train_config(**fields) -> TrainConfig:
    """A validated TrainConfig (presets applied), eager and float32 whatever the defaults become, and
    SAC unless `algorithm` says otherwise: the reference step here is SAC's."""
    return TrainConfig.model_validate({"compile": False, "precision": "float32", "algorithm": "sac", **fields})


# -- networks from their stored weights ---------------------------------------------------------


def member_mlp(ens, k: int, shared: torch.Tensor, member: torch.Tensor | None = None, act=torch.relu):
    """Member k of an EnsembleMLP as a plain MLP on [shared, member] (member: its unpadded inputs)."""
    h0 = ens.b_in.shape[-1]
    h = shared @ ens.w_shared[:, k * h0 : (k + 1) * h0] + ens.b_in[k, 0]
    if member is not None and member.shape[1]:
        h = h + member @ ens.w_member[k, : member.shape[1]]
    for w, b in zip(ens.weights, ens.biases, strict=True):
        h = act(h) @ w[k] + b[k, 0]
    return h


def q_values(critic, obs, action):
    """[n, B] Q_k(s, a) of a QEnsemble, member by member."""
    x = torch.cat([obs, action], 1)
    return torch.stack([member_mlp(critic.net, k, x)[:, 0] for k in range(critic.net.n)])


def v_value(value, obs):
    return member_mlp(value.net, 0, obs)[:, 0]


@dataclass
class Slot:
    block: int  # index into actor.blocks
    member: int
    out_max: int  # the block's padded output width


def tactic_slots(graph: StrategyGraph, trunk: str) -> dict[str, Slot]:
    """Where each tactic's weights live: blocks in level order, a level's tactics grouped by layer
    sizes and activation (first seen first), members in graph order within a group."""
    slots, block = {}, 0
    for level in graph.levels:
        groups: dict[tuple, list[str]] = {}
        for name in level:
            node = graph.node(name)
            key = ("head",) if trunk == "shared" else (node.hidden, node.activation)
            groups.setdefault(key, []).append(name)
        for names in groups.values():
            out_max = max(graph.node(n).action_dim for n in names)
            for k, name in enumerate(names):
                slots[name] = Slot(block, k, out_max)
            block += 1
    return slots


def check_layout(actor, policy) -> dict[str, Slot]:
    """Every network has the layer sizes the spec asks for (the brute force reads whatever is stored,
    so a wrong size would otherwise go unseen): the shared encoder obs -> hidden, each tactic's MLP
    (obs or features, + its conditioning inputs) -> its hidden sizes (or head_hidden) -> 2 x out_max."""
    graph, shared = actor.graph, policy.trunk == "shared"
    slots = tactic_slots(graph, policy.trunk)
    assert len(actor.blocks) == 1 + max(s.block for s in slots.values()), "block layout changed"

    def sizes(ens):
        return [tuple(ens.w_shared.shape[:1]) + (ens.b_in.shape[-1],)] + [tuple(w.shape[1:]) for w in ens.weights]

    if shared:
        h = tuple(policy.hidden)
        assert actor.encoder.n == 1 and sizes(actor.encoder) == list(zip((actor.obs_dim, *h[:-1]), h, strict=True))
    for name, slot in slots.items():
        block, node = actor.blocks[slot.block], graph.node(name)
        layers = tuple(policy.head_hidden) if shared else node.hidden
        widths = ((policy.hidden[-1] if shared else actor.obs_dim), *layers, 2 * slot.out_max)
        assert sizes(block) == list(zip(widths[:-1], widths[1:], strict=True)), name
        assert block.w_shared.shape[1] == block.n * layers[0]
        assert (block.w_member.shape[1] if block.w_member is not None else 0) >= graph.conditioning_dim(name)
    return slots


def reference_sample(actor, policy, obs: torch.Tensor, eps: torch.Tensor, deterministic: bool = False):
    """A reparameterised sample and its log-densities, one tactic at a time in topological order.

    eps: [B, A] standard-normal noise in env action order. Returns (action [B, A] in [-1, 1],
    node_lp [m, B] in graph order, means [B, A], log_stds [B, A]). The density is that of the env-unit
    action a = centre + half_range * tanh(x), x ~ N(mean, std): torch's Normal and TanhTransform,
    minus log(half_range)."""
    graph = actor.graph
    slots = check_layout(actor, policy)
    if policy.trunk == "shared":
        context = ACT[policy.activation](member_mlp(actor.encoder, 0, obs, act=ACT[policy.activation]))
        head_act = ACT[policy.activation]
    else:
        context = obs
    lo, hi = policy.log_std_min, policy.log_std_max
    actions: dict[str, torch.Tensor] = {}
    node_lp, columns, means, log_stds = [], {}, {}, {}
    for name in graph.order:
        node = graph.node(name)
        slot = slots[name]
        parents = graph.conditioning_inputs(name)
        cond = torch.cat([actions[p] for p in parents], 1) if parents else None
        act = head_act if policy.trunk == "shared" else ACT[node.activation]
        out = member_mlp(actor.blocks[slot.block], slot.member, context, cond, act=act)
        d = node.action_dim
        mean, raw = out[:, :d], out[:, slot.out_max : slot.out_max + d]
        if getattr(policy, "std", "log_std") == "clamped":  # the authors' head: the std itself, in [1e-6, 1]
            log_std = torch.clamp(raw, min=1e-6, max=1.0).log()
        else:  # a tanh-squashed log-std in [lo, hi]
            log_std = lo + (hi - lo) * (torch.tanh(raw) + 1) / 2
        idx = list(node.action_indices)
        x = mean if deterministic else mean + log_std.exp() * eps[:, idx]
        u = torch.tanh(x)
        actions[name] = u
        if not deterministic:
            half = actor.half_range[idx]
            lp = Normal(mean, log_std.exp()).log_prob(x) - TanhTransform().log_abs_det_jacobian(x, u) - half.log()
            node_lp.append(lp.sum(-1))
        for j, a in enumerate(idx):
            columns[a], means[a], log_stds[a] = u[:, j], mean[:, j], log_std[:, j]
    A = graph.action_dim
    stack = lambda d: torch.stack([d[a] for a in range(A)], 1)  # noqa: E731
    lp = torch.stack(node_lp) if node_lp else None
    return stack(columns), lp, stack(means), stack(log_stds)


def record_actor_noise(actor, seed: int = 0) -> list:
    """Make every sampling call of `actor` use noise drawn here and recorded: a list of
    (obs, grad_enabled, noise) per call, in call order."""
    calls = []
    g = torch.Generator().manual_seed(seed)
    original = type(actor).forward

    def forward(obs, noise=None):
        assert noise is None, "the update passed its own noise"
        noise = torch.randn(obs.shape[0], actor.action_dim, generator=g)
        calls.append(SimpleNamespace(obs=obs.detach().clone(), grad=torch.is_grad_enabled(), noise=noise))
        return original(actor, obs, noise=noise)

    actor.forward = forward
    return calls


def entropy_weighting(node_lp: torch.Tensor, alpha: torch.Tensor, entropy: str) -> torch.Tensor:
    """The update's entropy term per sample, written out: sum_i alpha_i log pi_i, over m for 'mean'."""
    m = node_lp.shape[0]
    alphas = alpha.expand(m) if alpha.numel() == 1 else alpha
    total = sum(alphas[i] * node_lp[i] for i in range(m))
    return total / m if entropy == "mean" else total


def log_half_range_sum(actor) -> float:
    return float(sum(math.log(h) for h in actor.half_range.tolist()))
