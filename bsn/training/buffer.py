"""A preallocated float32 replay buffer with its own seeded sampler."""

from __future__ import annotations

from typing import NamedTuple

import torch


class Batch(NamedTuple):
    obs: torch.Tensor
    action: torch.Tensor  # normalised to [-1, 1]
    reward: torch.Tensor
    next_obs: torch.Tensor
    done: torch.Tensor  # 1.0 where the target must not bootstrap (termination)


class ReplayBuffer:
    FIELDS = ("obs", "action", "reward", "next_obs", "done")

    def __init__(self, capacity: int, obs_dim: int, action_dim: int, seed: int = 0):
        self.capacity = capacity
        self.obs = torch.zeros(capacity, obs_dim)
        self.action = torch.zeros(capacity, action_dim)
        self.reward = torch.zeros(capacity)
        self.next_obs = torch.zeros(capacity, obs_dim)
        self.done = torch.zeros(capacity)
        self.pos = 0
        self.size = 0
        self.generator = torch.Generator().manual_seed(seed)
        # NumPy views of the same memory: a row write through them costs a fraction of torch indexing,
        # which matters once per environment step. Loading a checkpoint writes in place, so they stay valid.
        self._rows = [getattr(self, f).numpy() for f in self.FIELDS]

    def add(self, obs, action, reward: float, next_obs, done: bool) -> None:
        i = self.pos
        obs_rows, action_rows, rewards, next_obs_rows, dones = self._rows
        obs_rows[i] = obs
        action_rows[i] = action
        rewards[i] = reward
        next_obs_rows[i] = next_obs
        dones[i] = float(done)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int) -> Batch:
        idx = torch.randint(0, self.size, (batch_size,), generator=self.generator)
        return Batch(self.obs[idx], self.action[idx], self.reward[idx], self.next_obs[idx], self.done[idx])

    def __len__(self) -> int:
        return self.size

    # -- checkpoints: only the filled part is saved --------------------------
    def state_dict(self, with_data: bool = True) -> dict:
        state = {"pos": self.pos, "size": self.size, "generator": self.generator.get_state()}
        if with_data:
            state.update({f: getattr(self, f)[: self.size].clone() for f in self.FIELDS})
        return state

    def load_state_dict(self, state: dict) -> None:
        self.pos, self.size = int(state["pos"]), int(state["size"])
        self.generator.set_state(state["generator"])
        if "obs" in state:
            for f in self.FIELDS:
                getattr(self, f)[: self.size] = state[f]
        else:  # saved without data: an empty buffer that refills
            self.pos = self.size = 0
