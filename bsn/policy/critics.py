"""Soft Q critics (twin, one batched module) and the optional V network of SAC v1."""

from __future__ import annotations

import torch
from torch import nn

from bsn.policy.networks import EnsembleMLP


class QEnsemble(nn.Module):
    """n Q(s, a) networks evaluated together. Returns [n, B]."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...], n: int = 2):
        super().__init__()
        self.net = EnsembleMLP(n, obs_dim + action_dim, 0, tuple(hidden), 1)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], dim=1)).squeeze(-1)


class ValueNet(nn.Module):
    """V(s), for the paper preset. Returns [B]."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...]):
        super().__init__()
        self.net = EnsembleMLP(1, obs_dim, 0, tuple(hidden), 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)[0, :, 0]
