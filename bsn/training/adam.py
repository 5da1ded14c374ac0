"""Adam steps on the state of a torch.optim.Adam, without its per-call bookkeeping.

The optimiser state lives in the agent's `torch.optim.Adam` objects (so checkpoints, `state_dict`
and `load_state_dict` are torch's own). `adam_lists` reads it as flat lists; the eager update steps
them with torch's fused Adam kernel (`fused_adam_`, the kernel `Adam(fused=True).step()` calls, minus
the ~0.3 ms it spends regrouping ~20 tensors by device and dtype on every call), and the compiled
update with `adam_`, the same formula written out so that Inductor fuses it into the update's graph.
"""

from __future__ import annotations

from typing import NamedTuple

import torch


class AdamGroup(NamedTuple):
    """One parameter group of a plain Adam: its tensors and settings."""

    params: list[torch.Tensor]
    exp_avgs: list[torch.Tensor]
    exp_avg_sqs: list[torch.Tensor]
    steps: list[torch.Tensor]
    lr: float
    beta1: float
    beta2: float
    eps: float


def adam_lists(opt: torch.optim.Optimizer) -> list[AdamGroup]:
    """Every group of a plain Adam, creating its state the way torch.optim.Adam does at its first step.
    Built per call: a loaded checkpoint replaces the state tensors."""
    groups = []
    # Unlike torch's Adam, every parameter is stepped (a parameter without a gradient would get a zero
    # one); in BSAC every parameter of both optimisers is reached by its loss.
    for group in opt.param_groups:
        if group["amsgrad"] or group["weight_decay"] or group["maximize"] or group.get("decoupled_weight_decay"):
            raise ValueError("bsn's Adam step is plain Adam only (no amsgrad, weight decay, maximize)")
        params = group["params"]
        for p in params:
            state = opt.state[p]
            if "step" not in state:  # Adam's lazy initialisation (fused: a float32 0-dim step on p's device)
                state["step"] = torch.zeros((), dtype=torch.float32, device=p.device)
                state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
        states = [opt.state[p] for p in params]
        beta1, beta2 = group["betas"]
        groups.append(
            AdamGroup(
                list(params),
                [s["exp_avg"] for s in states],
                [s["exp_avg_sq"] for s in states],
                [s["step"] for s in states],
                float(group["lr"]),
                float(beta1),
                float(beta2),
                float(group["eps"]),
            )
        )
    return groups


def fused_adam_(group: AdamGroup, grads: list[torch.Tensor]) -> None:
    """torch's fused Adam kernel on one group, in place (eager mode)."""
    torch._foreach_add_(group.steps, 1)
    torch._fused_adam_(
        group.params,
        grads,
        group.exp_avgs,
        group.exp_avg_sqs,
        [],
        group.steps,
        amsgrad=False,
        lr=group.lr,
        beta1=group.beta1,
        beta2=group.beta2,
        weight_decay=0.0,
        eps=group.eps,
        maximize=False,
    )


def adam_(group: AdamGroup, grads: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """The fused kernel's formula written out, in place (traced by torch.compile). Returns the group's
    bias-correction scalars, one per parameter, which the compiled function returns so that Inductor
    stores them (see `update.FunctionalOptimizers`)."""
    beta1, beta2 = group.beta1, group.beta2
    t = torch.stack(group.steps).double() + 1  # the kernel's scalars are doubles; the tensors stay float32
    step_size = group.lr / (1 - beta1**t)
    bias_correction2_sqrt = (1 - beta2**t).sqrt()
    for i, (p, g, m, v, step) in enumerate(
        zip(group.params, grads, group.exp_avgs, group.exp_avg_sqs, group.steps, strict=True)
    ):
        step.add_(1)
        m.lerp_(g, 1 - beta1)
        v.mul_(beta2).addcmul_(g, g, value=1 - beta2)
        denom = v.sqrt() / bias_correction2_sqrt[i] + group.eps
        p.sub_(step_size[i] * m / denom)
    return step_size, bias_correction2_sqrt
