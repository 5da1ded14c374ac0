"""Batch renormalization (Ioffe 2017) over an ensemble of networks, as CrossQ's critics use it.

`EnsembleBatchRenorm` normalises [n, B, f] activations (n ensemble members) with per-member
statistics taken over the batch dimension, with the arithmetic of sb3-contrib's `BatchRenorm1d`
(tests/test_batch_renorm.py checks it against that layer): during the first `warmup_steps`
training passes it is plain batch normalisation; after them the batch statistics are corrected
towards the running ones by r = clamp(sigma_B / sigma, 1/r_max, r_max) and
d = clamp((mu_B - mu) / sigma, -d_max, d_max), both without gradients. Evaluation mode uses
the running statistics.

A training pass does not write the running statistics: it returns the batch's (mean, variance),
and `commit` folds them in afterwards. Inside a torch.func gradient transform a module may not
write its buffers, so the update returns them from the transform and commits them outside.
"""

from __future__ import annotations

import torch
from torch import nn


class EnsembleBatchRenorm(nn.Module):
    def __init__(
        self,
        n: int,
        features: int,
        momentum: float = 0.01,
        eps: float = 1e-3,
        warmup_steps: int = 100_000,
        r_max: float = 3.0,
        d_max: float = 5.0,
    ):
        super().__init__()
        self.momentum, self.eps, self.warmup_steps = momentum, eps, warmup_steps
        self.r_max, self.d_max = r_max, d_max
        self.scale = nn.Parameter(torch.ones(n, 1, features))
        self.bias = nn.Parameter(torch.zeros(n, 1, features))
        self.register_buffer("running_mean", torch.zeros(n, 1, features))
        self.register_buffer("running_var", torch.ones(n, 1, features))
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))  # training passes committed

    def forward(self, x: torch.Tensor, train: bool = False):
        """x: [n, B, f]. Evaluation: the normalised x. Training: (normalised x, (batch mean, batch var))."""
        if not train:
            return self._affine(x, self.running_mean, self.running_var)
        mean = x.mean(1, keepdim=True)
        var = x.var(1, keepdim=True)  # unbiased, as BatchRenorm1d
        # The renorm correction, chosen without a data-dependent branch so one compiled graph holds both.
        running_std = (self.running_var + self.eps).sqrt()
        warm = self.steps > self.warmup_steps
        r = ((var + self.eps).sqrt() / running_std).detach().clamp(1 / self.r_max, self.r_max)
        d = ((mean - self.running_mean) / running_std).detach().clamp(-self.d_max, self.d_max)
        r = torch.where(warm, r, torch.ones_like(r))
        d = torch.where(warm, d, torch.zeros_like(d))
        # sqrt(var) as BatchRenorm1d's; clamped since a unit that is zero over the whole batch (a dead
        # ReLU) has var 0, whose sqrt has an infinite gradient: 0 * inf would make NaN even where d is 0.
        out = self._affine(x, mean - d * var.clamp_min(1e-12).sqrt() / r, var / r**2)
        return out, (mean.detach(), var.detach())

    def _affine(self, x: torch.Tensor, mean: torch.Tensor, var: torch.Tensor) -> torch.Tensor:
        return self.scale * ((x - mean) / (var + self.eps).sqrt()) + self.bias

    @torch.no_grad()
    def commit(self, stats: tuple[torch.Tensor, torch.Tensor]) -> None:
        """Fold one training pass's batch statistics into the running ones (BatchRenorm1d's update)."""
        mean, var = stats
        self.running_mean.lerp_(mean, self.momentum)
        self.running_var.lerp_(var, self.momentum)
        self.steps.add_(1)
