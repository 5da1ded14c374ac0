"""FactorizedActor: the joint BSN policy pi(a|s) = prod_i pi_i(a_i | s, a_pa(i)).

Each tactic outputs a tanh-squashed diagonal Gaussian over its own actuators.
Tactics of one topological level run as one EnsembleMLP, so a forward pass costs
`graph.depth` sequential steps, not `len(graph)`. Children condition on their
parents' squashed actions in [-1, 1] (bound-independent), sampled with the
reparameterisation trick so the actor loss reaches parents through children.

Action spaces: the actor works in the normalised space u in [-1, 1]; `to_env`
maps to env units a = centre + half_range * u. `log_prob` is the density of the
env-unit action: Gaussian log-density - log(1 - tanh^2) - log(half_range).
A one-tactic graph is exactly SAC's actor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch import nn

from bsn.graph.strategy import StrategyGraph
from bsn.policy.networks import ACTIVATIONS, LOW_PRECISION_MIN_WIDTH, EnsembleMLP, traced_activation, wide_matmul

LOG_2 = math.log(2.0)
HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


class ActorOutput(NamedTuple):
    action: torch.Tensor  # [B, A] normalised to [-1, 1], env action order
    log_prob: torch.Tensor  # [B] joint log-density of the env-unit action
    node_log_prob: torch.Tensor  # [m, B] one row per tactic, in graph.order


@dataclass
class _Group:
    """Tactics of one level that share layer sizes: evaluated by one EnsembleMLP."""

    names: list[str]
    rows: torch.Tensor  # row of each tactic in node_log_prob (its index in graph.order)
    cond_index: torch.Tensor  # [G, c_max] indices into the action vector; pad -> the zero column
    out_index: torch.Tensor  # [n_valid] flat positions in [G * out_max] that are real outputs
    act_index: torch.Tensor  # [n_valid] action-vector index of each real output
    mask: torch.Tensor  # [G, 1, out_max] 1 for real outputs
    log_half_range: torch.Tensor  # [G, 1, out_max] log of each output's half range (0 on pads)
    out_max: int
    block_index: int  # which of FactorizedActor.blocks evaluates this group
    cond_rows: list[list[int]]  # cond_index as Python ints
    outputs: list[tuple[int, int, int]]  # (member, output column, action index) of each real output


class _Actions:
    """The action vector [B, A + 1] (ending in the zero column padded inputs point at) as sampling fills it.

    Eagerly a tensor read and written with index tensors. While torch.compile traces, a list of
    columns with the indices as Python ints, so that Inductor's kernels see fixed offsets: the
    index tensors became indirect, bounds-checked loads in the sampling kernels. Same values.
    """

    def __init__(self, zeros: torch.Tensor):
        self.static = torch.compiler.is_compiling()
        self.tensor = None if self.static else zeros
        self.columns = list(zeros.unbind(1)) if self.static else None

    def gather(self, group: _Group) -> torch.Tensor:
        """The group's conditioning inputs [G, B, c_max]."""
        if self.static:
            return torch.stack([torch.stack([self.columns[i] for i in row], -1) for row in group.cond_rows])
        return self.tensor[:, group.cond_index].transpose(0, 1)

    def write(self, group: _Group, squashed: torch.Tensor) -> None:
        """Store the group's squashed outputs [G, B, out_max] at their action indices."""
        if self.static:
            for g, j, a in group.outputs:
                self.columns[a] = squashed[g, :, j]
        else:
            values = squashed.transpose(0, 1).reshape(squashed.shape[1], -1)[:, group.out_index]
            self.tensor = self.tensor.index_copy(1, group.act_index, values)

    def result(self, action_dim: int) -> torch.Tensor:
        if self.static:
            return torch.stack(self.columns[:action_dim], 1)
        return self.tensor[:, :action_dim]


CLAMPED_STD_MIN = 1e-6  # policy.std: clamped (the authors' reparam_noise)


def squashed_log_prob(pre_tanh: torch.Tensor, eps: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Per-dimension log-density of tanh(pre_tanh), with pre_tanh = mean + std * eps ~ N(mean, std).

    log N(x) - log(1 - tanh(x)^2). The standardised value (x - mean) / std is eps itself, so the
    Gaussian part needs no division (its gradient is the same: eps does not depend on the weights).
    The Jacobian is written as 2(log 2 - x - softplus(-2x)) for stability.
    """
    gaussian = -0.5 * eps * eps - log_std - HALF_LOG_2PI
    log_det = 2.0 * (LOG_2 - pre_tanh - nn.functional.softplus(-2.0 * pre_tanh))
    return gaussian - log_det


@dataclass
class _LogProbBucket:
    """Groups whose outputs have the same padded width: their log-probs are one computation."""

    groups: list[int]  # positions in FactorizedActor._flat_groups
    mask: torch.Tensor | None  # [G, 1, out_max], None when no group has padding
    log_half_range: torch.Tensor  # [G, 1, out_max]


class FactorizedActor(nn.Module):
    def __init__(
        self,
        graph: StrategyGraph,
        obs_dim: int,
        *,
        trunk: str = "separate",
        hidden: tuple[int, ...] = (256, 256),
        head_hidden: tuple[int, ...] = (64,),
        activation: str = "relu",
        log_std_min: float = -5.0,
        log_std_max: float = 2.0,
        std: str = "log_std",
    ):
        super().__init__()
        if std not in ("log_std", "clamped"):
            raise ValueError(f"unknown std parameterisation {std!r}")
        self.std = std
        low, high = graph.action_low, graph.action_high
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low)):
            raise ValueError("every actuator needs finite bounds with high > low to squash actions into them")
        self.graph = graph
        self.obs_dim, self.action_dim = obs_dim, graph.action_dim
        self.log_std_min, self.log_std_max = log_std_min, log_std_max
        self.register_buffer("_log_std_centre", torch.tensor(0.5 * (log_std_min + log_std_max)), persistent=False)
        self.register_buffer("centre", torch.as_tensor((high + low) / 2, dtype=torch.float32))
        self.register_buffer("half_range", torch.as_tensor((high - low) / 2, dtype=torch.float32))
        self.trunk = trunk
        if trunk == "shared":
            # One observation encoder whose last hidden layer is the features every head reads.
            self.encoder = EnsembleMLP(1, obs_dim, 0, tuple(hidden[:-1]), hidden[-1], activation)
            self._encoder_act = ACTIVATIONS[activation]
            context_dim = hidden[-1]
        else:
            self.encoder = None
            context_dim = obs_dim
        self.context_dim = context_dim
        order_row = {name: i for i, name in enumerate(graph.order)}
        self._groups: list[list[_Group]] = []
        self.blocks = nn.ModuleList()
        for level in graph.levels:
            by_shape: dict[tuple, list[str]] = {}
            for name in level:
                node = graph.node(name)
                layers = tuple(head_hidden) if trunk == "shared" else node.hidden
                act = activation if trunk == "shared" else node.activation
                by_shape.setdefault((layers, act), []).append(name)
            level_groups = []
            for (layers, act), names in by_shape.items():
                level_groups.append(self._make_group(names, order_row, context_dim, layers, act))
            self._groups.append(level_groups)
        # Log-probs are computed after sampling, once per output width rather than once per group:
        # for a chain such as hip -> knee -> ankle that is one computation instead of three.
        self._flat_groups = [g for level in self._groups for g in level]
        buckets: dict[int, list[int]] = {}
        for i, group in enumerate(self._flat_groups):
            buckets.setdefault(group.out_max, []).append(i)
        self._buckets = []
        for members in buckets.values():
            groups = [self._flat_groups[i] for i in members]
            mask = torch.cat([g.mask for g in groups])
            self._buckets.append(
                _LogProbBucket(
                    members, None if bool(mask.all()) else mask, torch.cat([g.log_half_range for g in groups])
                )
            )
        # Row r of the concatenated bucket results is tactic bucket_rows[r]; node_lp wants graph order.
        bucket_rows = torch.cat([self._flat_groups[i].rows for b in self._buckets for i in b.groups])
        self._lp_order = torch.argsort(bucket_rows)

    def _apply(self, fn, recurse=True):
        """`.to(device)` and friends move the groups' index and mask tensors too (they are not buffers:
        they live in small dataclasses, so each group's parts stay together)."""
        super()._apply(fn, recurse)
        for holder in [*self._flat_groups, *self._buckets]:
            for name, value in vars(holder).items():
                if isinstance(value, torch.Tensor):
                    setattr(holder, name, fn(value))
        self._lp_order = fn(self._lp_order)
        return self

    def _make_group(self, names, order_row, context_dim, layers, act) -> _Group:
        graph = self.graph
        nodes = [graph.node(n) for n in names]
        conds = [[i for p in graph.conditioning_inputs(n) for i in graph.node(p).action_indices] for n in names]
        c_max = max(len(c) for c in conds)
        out_max = max(node.action_dim for node in nodes)
        pad = self.action_dim  # index of the zero column appended to the action vector
        cond_index = torch.full((len(names), c_max), pad, dtype=torch.long)
        mask = torch.zeros(len(names), 1, out_max)
        log_half = torch.zeros(len(names), 1, out_max)
        out_index, act_index = [], []
        half = self.half_range
        for g, (node, cond) in enumerate(zip(nodes, conds, strict=True)):
            cond_index[g, : len(cond)] = torch.as_tensor(cond, dtype=torch.long)
            for j, a in enumerate(node.action_indices):
                mask[g, 0, j] = 1.0
                log_half[g, 0, j] = torch.log(half[a])
                out_index.append(g * out_max + j)
                act_index.append(a)
        block = EnsembleMLP(
            len(names),
            context_dim,
            c_max,
            layers,
            2 * out_max,
            act,
            fan_in=[context_dim + len(c) for c in conds],
        )
        self.blocks.append(block)
        return _Group(
            names,
            torch.as_tensor([order_row[n] for n in names]),
            cond_index,
            torch.as_tensor(out_index),
            torch.as_tensor(act_index),
            mask,
            log_half,
            out_max,
            len(self.blocks) - 1,
            cond_index.tolist(),
            [(pos // out_max, pos % out_max, a) for pos, a in zip(out_index, act_index, strict=True)],
        )

    # -- core ------------------------------------------------------------------
    def _context(self, obs: torch.Tensor, full_precision: bool = False) -> torch.Tensor:
        if self.encoder is None:
            return obs
        return traced_activation(self._encoder_act)(self.encoder(obs, full_precision=full_precision)[0])

    def _head_products(self, context: torch.Tensor, full_precision: bool) -> list[torch.Tensor | None]:
        """With the shared trunk, every head's first-layer product with the features, as one matmul
        across levels (they all read the same features), split per block; [None, ...] otherwise.

        One [B, features] x [features, sum of the heads' widths] product, and one of each in the
        backward pass, instead of a narrow batched matmul per level and pass. (The agent gives every
        block the same compute dtype, so the first block's stands for all.)"""
        if self.encoder is None:
            return [None] * len(self.blocks)
        weights = [block.w_shared for block in self.blocks]
        # bf16 as each head's own layer would have it: only if every head is wide enough.
        narrowest = min(block.b_in.shape[-1] for block in self.blocks)
        low = self.blocks[0].low_precision(full_precision) if narrowest >= LOW_PRECISION_MIN_WIDTH else None
        merged = wide_matmul(context, torch.cat(weights, 1), low)
        return list(merged.split([w.shape[1] for w in weights], 1))

    def _dist_params(
        self, block: EnsembleMLP, group: _Group, context, actions, full_precision: bool = False, shared_product=None
    ):
        """Mean and log-std [G, B, out_max] of one group given the actions so far (see `_Actions`)."""
        member = actions.gather(group) if block.member_in else None  # [G, B, c_max]
        out = block(context, member, full_precision=full_precision, shared_product=shared_product)
        mean, raw = out.view(*out.shape[:-1], 2, group.out_max).unbind(-2)
        if self.std == "clamped":  # the BSAC authors' head: std itself, linear, clamped to [1e-6, 1]
            return mean, raw.clamp(CLAMPED_STD_MIN, 1.0).log()
        # log_std_min + (max - min) * (tanh(raw) + 1) / 2, written as two operations.
        half_width = 0.5 * (self.log_std_max - self.log_std_min)
        log_std = torch.add(self._log_std_centre, torch.tanh(raw), alpha=half_width)
        return mean, log_std

    def _run(
        self,
        obs: torch.Tensor,
        deterministic: bool,
        with_log_prob: bool,
        noise: torch.Tensor | None = None,
        full_precision: bool = False,
    ):
        """Tactics level by level. `noise` [B, A] (standard normal, env action order) replaces the
        sampler's draws, so another implementation can be compared sample for sample.
        `full_precision`: float32 throughout, whatever the blocks' compute_dtype (for acting)."""
        batch = obs.shape[0]
        context = self._context(obs, full_precision)
        head_products = self._head_products(context, full_precision)
        actions = _Actions(obs.new_zeros(batch, self.action_dim + 1))
        samples = []  # (pre-tanh, eps, log_std) of each group, in _flat_groups order
        for level_groups in self._groups:
            updates = []
            for group in level_groups:
                block = self.blocks[group.block_index]
                mean, log_std = self._dist_params(
                    block, group, context, actions, full_precision, head_products[group.block_index]
                )
                if deterministic:
                    pre = mean
                else:
                    if noise is None:
                        eps = torch.randn_like(mean)
                    else:  # scatter the given noise into this group's padded [G, B, out_max] layout
                        flat = noise.new_zeros(batch, mean.shape[0] * group.out_max)
                        flat = flat.index_copy(1, group.out_index, noise[:, group.act_index])
                        eps = flat.view(batch, mean.shape[0], group.out_max).transpose(0, 1)
                    pre = torch.addcmul(mean, torch.exp(log_std), eps)
                    samples.append((pre, eps, log_std))
                updates.append((group, torch.tanh(pre)))
            # A level's tactics only read earlier levels, so write all of its actions at once.
            for group, squashed in updates:
                actions.write(group, squashed)
        return actions.result(self.action_dim), self._node_log_probs(samples) if with_log_prob else None

    def _node_log_probs(self, samples: list) -> torch.Tensor:
        """[m, B] log-density of each tactic's env-unit action, one computation per output width."""
        per_bucket = []
        for bucket in self._buckets:
            parts = [samples[i] for i in bucket.groups]
            pre, eps, log_std = (torch.cat(t) if len(parts) > 1 else t[0] for t in zip(*parts, strict=True))
            per_dim = squashed_log_prob(pre, eps, log_std) - bucket.log_half_range
            if bucket.mask is not None:
                per_dim = per_dim * bucket.mask
            per_bucket.append(per_dim.sum(-1))
        lp = torch.cat(per_bucket) if len(per_bucket) > 1 else per_bucket[0]
        return lp[self._lp_order]

    def forward(self, obs: torch.Tensor, noise: torch.Tensor | None = None) -> ActorOutput:
        """A reparameterised sample, with joint and per-tactic log-probs."""
        actions, node_lp = self._run(obs, deterministic=False, with_log_prob=True, noise=noise)
        return ActorOutput(actions, node_lp.sum(0), node_lp)

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = True, noise: torch.Tensor | None = None) -> torch.Tensor:
        """Normalised actions [B, A] for acting: the means (deterministic) or a sample (drawn with
        `noise`'s standard-normal values [B, A] where given, e.g. colored exploration noise).

        Always float32: bf16 pays only in the update's large batched matmuls; for a few observations
        its casts cost more than they save, and the float32 master weights are the policy."""
        return self._run(obs, deterministic=deterministic, with_log_prob=False, noise=noise, full_precision=True)[0]

    def to_env(self, normalised: torch.Tensor) -> torch.Tensor:
        return self.centre + self.half_range * normalised

    @property
    def node_action_dims(self) -> list[int]:
        return [self.graph.node(n).action_dim for n in self.graph.order]


def build_actor(graph: StrategyGraph, obs_dim: int, policy) -> FactorizedActor:
    """The actor a spec's `policy:` block describes."""
    return FactorizedActor(
        graph,
        obs_dim,
        trunk=policy.trunk,
        hidden=tuple(policy.hidden),
        head_hidden=tuple(policy.head_hidden),
        activation=policy.activation,
        log_std_min=policy.log_std_min,
        log_std_max=policy.log_std_max,
        std=policy.std,
    )


class DeterministicPolicy(nn.Module):
    """Inference only: observation in, the means' action in env units out (for eval and export)."""

    def __init__(self, actor: FactorizedActor):
        super().__init__()
        self.actor = actor

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        actions = self.actor._run(obs, deterministic=True, with_log_prob=False, full_precision=True)[0]
        return self.actor.to_env(actions)
