"""Batched MLPs: several independent networks evaluated as one set of matmuls.

`EnsembleMLP` holds `n` MLPs with the same layer sizes as stacked weights. Its
first layer takes a *shared* input (the same for every member: the observation,
or observation and action for critics) plus an optional *per-member* input (a
tactic's parents' actions, zero-padded to the widest member). The shared weight is
stored as one [in, n*h] matrix (the layout codegen and checkpoints rely on) and
applied as a baddbmm over the members; every later layer is a baddbmm too. Twin
critics are n=2; the tactics of one topological level are n=len(level).

`compute_dtype = torch.bfloat16` runs the wide layers (fan-in and fan-out both at
least LOW_PRECISION_MIN_WIDTH: the hidden-to-hidden matmuls, a shared encoder's
feature layer, and the shared-trunk heads' first layer on those features, which
FactorizedActor computes with `wide_matmul`) in bf16 from float32 master weights, the usual mixed-precision recipe.
Layers on raw observations and actions, and narrow outputs (Q-values, means), stay
float32, so what the losses see keeps float32 resolution.
"""

from __future__ import annotations

import math

import torch
from torch import nn

LOW_PRECISION_MIN_WIDTH = 64  # narrower layers gain nothing from bf16 matmuls and would lose precision

ACTIVATIONS = {
    "relu": nn.functional.relu,
    "tanh": torch.tanh,
    "elu": nn.functional.elu,
    "gelu": nn.functional.gelu,
    "silu": nn.functional.silu,
}


class EnsembleMLP(nn.Module):
    """n MLPs: y[k] = MLP_k([shared, member[k]]). Output shape [n, B, out]."""

    def __init__(
        self,
        n: int,
        shared_in: int,
        member_in: int,
        hidden: tuple[int, ...],
        out: int,
        activation: str = "relu",
        fan_in: list[int] | None = None,
    ):
        super().__init__()
        self.n, self.shared_in, self.member_in, self.out = n, shared_in, member_in, out
        self.act = ACTIVATIONS[activation]
        h0 = hidden[0] if hidden else out  # no hidden layers: a single (batched) linear map
        self.w_shared = nn.Parameter(torch.empty(shared_in, n * h0))
        self.w_member = nn.Parameter(torch.empty(n, member_in, h0)) if member_in else None
        self.b_in = nn.Parameter(torch.empty(n, 1, h0))
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        sizes = [h0, *hidden[1:], out] if hidden else [out]
        for a, b in zip(sizes[:-1], sizes[1:], strict=True):
            self.weights.append(nn.Parameter(torch.empty(n, a, b)))
            self.biases.append(nn.Parameter(torch.empty(n, 1, b)))
        self.reset_parameters(fan_in)
        self.compute_dtype = torch.float32  # not saved: a property of the process, not of the weights

    @torch.no_grad()
    def reset_parameters(self, fan_in: list[int] | None = None) -> None:
        """nn.Linear's default init, per member, with each member's true (unpadded) fan-in."""
        h0 = self.b_in.shape[-1]
        for k in range(self.n):
            fin = fan_in[k] if fan_in else self.shared_in + self.member_in
            bound = 1.0 / math.sqrt(fin)
            self.w_shared[:, k * h0 : (k + 1) * h0].uniform_(-bound, bound)
            if self.w_member is not None:
                self.w_member[k].uniform_(-bound, bound)
            self.b_in[k].uniform_(-bound, bound)
            for w, b in zip(self.weights, self.biases, strict=True):
                bound = 1.0 / math.sqrt(w.shape[1])
                w[k].uniform_(-bound, bound)
                b[k].uniform_(-bound, bound)

    def forward(
        self,
        shared: torch.Tensor,
        member: torch.Tensor | None = None,
        full_precision: bool = False,
        shared_product: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """shared: [B, shared_in]; member: [n, B, member_in] or None. `full_precision` ignores
        compute_dtype (acting on one observation, where casts would cost more than bf16 saves).
        `shared_product`: `shared @ w_shared` [B, n*h] computed by the caller (FactorizedActor's
        shared trunk computes every head's in one matmul); `shared` then only gives the batch size."""
        batch = shared.shape[0]
        low = self.low_precision(full_precision)
        if shared_product is None:
            # The first layer as one baddbmm straight into [n, B, h]: the stored [in, n*h] weight seen
            # as [n, in, h], the shared input broadcast over members (no [B, n*h] -> [n, B, h] copy).
            w_first = self.w_shared.view(self.shared_in, self.n, -1).transpose(0, 1)
            x = shared.expand(self.n, batch, self.shared_in)
            h = _layer(self.b_in, x, w_first, None)  # raw observations (and actions): float32
        else:
            h = shared_product.view(batch, self.n, -1).transpose(0, 1) + self.b_in
        if self.w_member is not None and member is not None:
            h = h + torch.bmm(member, self.w_member)  # parents' actions: narrow, always float32
        act = traced_activation(self.act)
        for w, b in zip(self.weights, self.biases, strict=True):
            h = _layer(b, act(h), w, low)
        return h.float()

    def low_precision(self, full_precision: bool = False) -> torch.dtype | None:
        """The dtype of this module's wide layers, or None for float32."""
        return None if full_precision or self.compute_dtype == torch.float32 else self.compute_dtype


def _low_if_wide(weight: torch.Tensor, low: torch.dtype | None) -> torch.dtype | None:
    """`low` if the layer is wide enough to run in it (see the module docstring), else None (float32)."""
    return low if low is not None and min(weight.shape[-2:]) >= LOW_PRECISION_MIN_WIDTH else None


def wide_matmul(x: torch.Tensor, weight: torch.Tensor, low: torch.dtype | None) -> torch.Tensor:
    """x @ weight (2-D), in `low` precision if given and the layer is wide."""
    low = _low_if_wide(weight, low)
    return x.to(low) @ weight.to(low) if low else x.float() @ weight


def _layer(bias: torch.Tensor, x: torch.Tensor, weight: torch.Tensor, low: torch.dtype | None) -> torch.Tensor:
    """bias + x @ weight, in `low` precision if given and the layer is wide."""
    low = _low_if_wide(weight, low)
    if low:
        return _affine(bias.to(low), x.to(low), weight.to(low))
    return _affine(bias, x.float(), weight)


def _affine(bias: torch.Tensor, x: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """bias + x @ weight over the members. Eagerly one baddbmm; while compiling, a bmm and an add that
    Inductor fuses into the next activation (its baddbmm first copies the broadcast bias to full size)."""
    if torch.compiler.is_compiling():
        return torch.bmm(x, weight) + bias
    return torch.baddbmm(bias, x, weight)


def traced_activation(act):
    """`act`, or while torch.compile traces, a ReLU that compiles well on the CPU (see below)."""
    if act is nn.functional.relu and torch.compiler.is_compiling():
        return _ReluSavingOutput.apply
    return act


class _ReluSavingOutput(torch.autograd.Function):
    """ReLU whose backward reads its saved output instead of a mask, for torch.compile.

    With the built-in relu, Inductor's partitioner saves the `out <= 0` mask as a bool tensor, and
    the C++ it emits for vectorised bool stores runs as a scalar loop on this toolchain (~0.7 ms per
    [2, 256, 256] activation, against ~15 us for the arithmetic). Multiplying by sign(out) keeps
    everything in the activation's dtype and vectorised; the gradient is the same (0 where out is
    0, 1 elsewhere) for finite gradients.
    """

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        out = torch.relu(x)
        ctx.save_for_backward(out)
        return out

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        (out,) = ctx.saved_tensors
        return grad * torch.sign(out)
