"""A preallocated float32 replay buffer with its own seeded sampler, on the update's device."""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    obs: torch.Tensor
    action: torch.Tensor  # normalised to [-1, 1]
    reward: torch.Tensor
    next_obs: torch.Tensor
    done: torch.Tensor  # 1.0 where the target must not bootstrap (termination)


class ReplayBuffer:
    FIELDS = ("obs", "action", "reward", "next_obs", "done")

    def __init__(self, capacity: int, obs_dim: int, action_dim: int, seed: int = 0, device="cpu"):
        self.capacity = capacity
        self.device = torch.device(device)
        zeros = functools.partial(torch.zeros, device=self.device)
        self.obs = zeros(capacity, obs_dim)
        self.action = zeros(capacity, action_dim)
        self.reward = zeros(capacity)
        self.next_obs = zeros(capacity, obs_dim)
        self.done = zeros(capacity)
        self.pos = 0
        self.size = 0
        self.seed = seed
        self.generator = torch.Generator(self.device).manual_seed(seed)  # sampling runs where the data is
        # On the CPU, NumPy views of the same memory: a row write through them costs a fraction of torch
        # indexing, which matters once per environment step. Loading a checkpoint writes in place, so they
        # stay valid. On a GPU, rows are copied in as tensors.
        self._rows = [getattr(self, f).numpy() for f in self.FIELDS] if self.device.type == "cpu" else None

    def add(self, obs, action, reward: float, next_obs, done: bool) -> None:
        i = self.pos
        if self._rows is not None:
            obs_rows, action_rows, rewards, next_obs_rows, dones = self._rows
            obs_rows[i] = obs
            action_rows[i] = action
            rewards[i] = reward
            next_obs_rows[i] = next_obs
            dones[i] = float(done)
        else:
            row = np.concatenate([obs, action, [reward], next_obs, [float(done)]]).astype(np.float32)
            row = torch.from_numpy(row).to(self.device, non_blocking=True)  # one copy per step
            fields = (self.obs, self.action, self.reward, self.next_obs, self.done)
            start = 0
            for field in fields:
                width = field.shape[1] if field.dim() == 2 else 1
                field[i] = row[start : start + width] if field.dim() == 2 else row[start]
                start += width
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int) -> Batch:
        idx = torch.randint(0, self.size, (batch_size,), generator=self.generator, device=self.device)
        return Batch(self.obs[idx], self.action[idx], self.reward[idx], self.next_obs[idx], self.done[idx])

    def __len__(self) -> int:
        return self.size

    # -- checkpoints: only the filled part is saved --------------------------
    def state_dict(self, with_data: bool = True) -> dict:
        state = {
            "pos": self.pos,
            "size": self.size,
            "generator": self.generator.get_state(),
            "generator_device": self.device.type,
        }
        if with_data:
            state.update({f: getattr(self, f)[: self.size].clone() for f in self.FIELDS})
        return state

    def load_state_dict(self, state: dict) -> None:
        self.pos, self.size = int(state["pos"]), int(state["size"])
        if state.get("generator_device", "cpu") == self.device.type:
            self.generator.set_state(state["generator"])
        else:  # saved on another kind of device: its sampler state does not transfer; reseed, offset by the step
            self.generator.manual_seed(self.seed + self.size)
        if "obs" in state:
            for f in self.FIELDS:
                getattr(self, f)[: self.size] = state[f]
        else:  # saved without data: an empty buffer that refills
            self.pos = self.size = 0
