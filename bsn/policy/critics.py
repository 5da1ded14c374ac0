"""Soft Q critics (twin, one batched module), CrossQ's batch-renormalised twin critics, and the
optional V network of SAC v1."""

from __future__ import annotations

import math

import torch
from torch import nn

from bsn.policy.batch_renorm import EnsembleBatchRenorm
from bsn.policy.networks import EnsembleMLP, _layer, traced_activation


class QEnsemble(nn.Module):
    """n Q(s, a) networks evaluated together. Returns [n, B]."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...], n: int = 2):
        super().__init__()
        self.net = EnsembleMLP(n, obs_dim + action_dim, 0, tuple(hidden), 1)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], dim=1)).squeeze(-1)


class RenormQEnsemble(nn.Module):
    """CrossQ's critics: n Q(s, a) networks with batch renormalization before every linear layer
    (on the input and after each hidden activation), as sb3-contrib's CrossQCritic. Returns [n, B];
    `train=True` normalises with the batch's statistics and returns (q, the statistics to `commit`).

    `renorm`: EnsembleBatchRenorm's keyword arguments (momentum, eps, warmup_steps, r_max, d_max)."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...], renorm: dict, n: int = 2):
        super().__init__()
        sizes = [obs_dim + action_dim, *hidden, 1]
        self.norms = nn.ModuleList(EnsembleBatchRenorm(n, fan_in, **renorm) for fan_in in sizes[:-1])
        self.weights = nn.ParameterList(
            nn.Parameter(torch.empty(n, a, b)) for a, b in zip(sizes[:-1], sizes[1:], strict=True)
        )
        self.biases = nn.ParameterList(nn.Parameter(torch.empty(n, 1, b)) for b in sizes[1:])
        with torch.no_grad():  # nn.Linear's default init, per member
            for w, b in zip(self.weights, self.biases, strict=True):
                bound = 1.0 / math.sqrt(w.shape[1])
                w.uniform_(-bound, bound)
                b.uniform_(-bound, bound)
        self.n = n
        self.compute_dtype = torch.float32  # as EnsembleMLP's: bf16 for the wide hidden matmuls

    def forward(self, obs: torch.Tensor, action: torch.Tensor, train: bool = False):
        x = torch.cat([obs, action], dim=1).expand(self.n, -1, -1)
        low = None if self.compute_dtype == torch.float32 else self.compute_dtype
        stats = []
        last = len(self.weights) - 1
        relu = traced_activation(nn.functional.relu)
        for i, (norm, w, b) in enumerate(zip(self.norms, self.weights, self.biases, strict=True)):
            if train:
                x, batch_stats = norm(x.float(), train=True)
                stats.append(batch_stats)
            else:
                x = norm(x.float())
            x = _layer(b, x, w, low)
            if i < last:
                x = relu(x)
        q = x.float().squeeze(-1)
        return (q, tuple(stats)) if train else q

    def commit(self, stats: tuple) -> None:
        """Fold a training pass's batch statistics into every layer's running statistics."""
        for norm, layer_stats in zip(self.norms, stats, strict=True):
            norm.commit(layer_stats)


class ValueNet(nn.Module):
    """V(s), for the paper preset. Returns [B]."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...]):
        super().__init__()
        self.net = EnsembleMLP(1, obs_dim, 0, tuple(hidden), 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)[0, :, 0]
