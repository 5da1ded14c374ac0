"""SAC / BSAC / CrossQ losses and targets as pure functions of the networks and a batch (critic_loss and
crossq_critic_loss also return the Q values, and CrossQ's the batch statistics of its pass).

Notation: node_lp[i] = log pi_i(a_i | s, a_pa(i)); the joint log pi = sum_i node_lp[i].
The entropy term E(s) is alpha-weighted (`entropy`, train.entropy): 'sum' gives alpha * log pi (the
exact joint, SAC's eq. 5 applied to the BSN's joint policy); 'mean' gives
(1/m) sum_i alpha_i log pi_i, the paper's weighting. Per-node temperatures weight
each tactic by its own alpha_i.
"""

from __future__ import annotations

import torch
from torch import nn

from bsn.policy.actor import FactorizedActor
from bsn.training.buffer import Batch


def entropy_term(node_lp: torch.Tensor, alpha: torch.Tensor, entropy: str) -> torch.Tensor:
    """sum_i alpha_i * log pi_i (alpha of shape [1] or [m]), divided by m for 'mean'. Shape [B]."""
    weighted = (alpha.view(-1, 1) * node_lp).sum(0)
    return weighted / node_lp.shape[0] if entropy == "mean" else weighted


def q_target(
    batch: Batch,
    actor: FactorizedActor,
    critic_target: nn.Module,
    alpha: torch.Tensor,
    gamma: float,
    reward_scale: float,
    entropy: str,
) -> torch.Tensor:
    """Soft Bellman target with target Q networks (SAC v2):
    y = scale*r + gamma*(1-d)*(min_k Q'_k(s', a') - E(s')), a' ~ pi(.|s')."""
    with torch.no_grad():
        nxt = actor(batch.next_obs)
        q_next = critic_target(batch.next_obs, nxt.action).min(0).values
        soft_v = q_next - entropy_term(nxt.node_log_prob, alpha, entropy)
        return reward_scale * batch.reward + gamma * (1.0 - batch.done) * soft_v


def crossq_critic_loss(
    critic: nn.Module,
    batch: Batch,
    next_pi,
    alpha: torch.Tensor,
    gamma: float,
    reward_scale: float,
    entropy: str,
) -> tuple[torch.Tensor, torch.Tensor, tuple]:
    """CrossQ: one training-mode pass of the critics over (s, a) and (s', a') stacked, so the batch
    statistics are those of the mixture; the next-state half, detached, gives the target
    y = scale*r + gamma*(1-d)*(min_k Q_k(s', a') - E(s')), a' ~ pi(.|s') drawn without gradients
    (`next_pi`). No target networks. Returns (the twin critics' summed TD loss, q [2, B], the
    pass's batch statistics for `commit`)."""
    n = batch.obs.shape[0]
    joint_obs = torch.cat([batch.obs, batch.next_obs])
    joint_action = torch.cat([batch.action, next_pi.action.detach()])
    q_joint, stats = critic(joint_obs, joint_action, train=True)
    q, q_next = q_joint[:, :n], q_joint[:, n:].detach()
    soft_v = q_next.min(0).values - entropy_term(next_pi.node_log_prob.detach(), alpha, entropy)
    target = reward_scale * batch.reward + gamma * (1.0 - batch.done) * soft_v
    return ((q - target) ** 2).mean(1).sum(), q, stats


def q_target_from_value(batch: Batch, value_target: nn.Module, gamma: float, reward_scale: float) -> torch.Tensor:
    """SAC v1 / the paper: y = scale*r + gamma*(1-d)*V'(s')."""
    with torch.no_grad():
        return reward_scale * batch.reward + gamma * (1.0 - batch.done) * value_target(batch.next_obs)


def critic_loss(critic: nn.Module, batch: Batch, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Sum over the twin critics of the mean squared TD error. Returns (loss, q [2, B])."""
    q = critic(batch.obs, batch.action)
    return ((q - target) ** 2).mean(1).sum(), q


def value_target(
    critic: nn.Module, actor: FactorizedActor, obs: torch.Tensor, alpha: torch.Tensor, entropy: str
) -> torch.Tensor:
    """SAC v1's target for V(s): min_k Q_k(s, a) - E(s), a ~ pi(.|s), one sample."""
    with torch.no_grad():
        pi = actor(obs)
        return critic(obs, pi.action).min(0).values - entropy_term(pi.node_log_prob, alpha, entropy)


def value_regression(value: nn.Module, obs: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean squared error of V(s) against its target."""
    return ((value(obs) - target) ** 2).mean()


def actor_loss(pi, q_pi: torch.Tensor, alpha: torch.Tensor, entropy: str) -> torch.Tensor:
    """E_s[E(s) - min_k Q_k(s, a)] with a reparameterised a ~ pi(.|s)."""
    return (entropy_term(pi.node_log_prob, alpha, entropy) - q_pi).mean()


def temperature_loss(log_alpha: torch.Tensor, node_lp: torch.Tensor, target_entropy: torch.Tensor) -> torch.Tensor:
    """Shared alpha ([1]): -log alpha * (log pi + H_target); per node ([m]): the same per tactic."""
    node_lp = node_lp.detach()
    lp = node_lp.sum(0, keepdim=True) if log_alpha.numel() == 1 else node_lp
    return -(log_alpha.view(-1, 1) * (lp + target_entropy.view(-1, 1))).mean(1).sum()
