"""Temporally correlated exploration noise for the actor's samples: colored noise.

SAC-style learners explore by sampling a = tanh(mean + std * eps) with eps white (independent at
every step). On a robot driven at 20-50 Hz through stiff joint servos, white noise only jitters the
joints around the mean; a leg swing needs the same push for many steps in a row. Colored noise
(Eberhard et al., "Pink Noise Is All You Need", ICLR 2023) draws each action dimension's eps for a
whole episode at once as a Gaussian sequence whose power falls as 1/f^beta: beta 0 is white noise
(the default, and then this module is not used), 1 pink (the paper's recommended default), 2 red
(a random walk's spectrum). Every eps stays a standard normal sample at each step, so the policy's
log-probabilities and the update are unchanged; only the order of the draws in time is correlated.

The sequences are made with the Timmer-Koenig method: random Fourier coefficients scaled by
f^(-beta/2), inverse FFT, divided by the exact standard deviation of the result. The lowest
frequency is 1/length (the DC coefficient takes its amplitude), as in the paper's implementation.
"""

from __future__ import annotations

import numpy as np
import torch


def colored_sequences(beta: float, dims: int, length: int, rng: np.random.Generator) -> np.ndarray:
    """`dims` independent Gaussian sequences of `length` steps with power spectrum 1/f^beta,
    each with zero mean and unit variance at every step. Shape [length, dims]."""
    if length < 2:
        return rng.standard_normal((length, dims))
    freqs = np.fft.rfftfreq(length)
    freqs[0] = freqs[1]  # the lowest frequency a sequence this long can hold
    scale = freqs ** (-beta / 2.0)
    real = rng.standard_normal((dims, freqs.size)) * scale
    imag = rng.standard_normal((dims, freqs.size)) * scale
    imag[:, 0] = 0.0  # a real signal: the DC coefficient is real,
    nyquist = length % 2 == 0
    if nyquist:
        imag[:, -1] = 0.0  # and so is the Nyquist one when the length is even
    # x_t = (X_0 + 2 sum_k Re(X_k e^{i w_k t}) [+ X_N (-1)^t]) / length; each complex X_k = s_k (a + ib)
    # adds 4 s_k^2 to length^2 Var(x_t), a real-only one s_k^2.
    weights = np.full(freqs.size, 4.0)
    weights[0] = 1.0
    if nyquist:
        weights[-1] = 1.0
    std = np.sqrt(np.sum(weights * scale**2)) / length
    signal = np.fft.irfft(real + 1j * imag, n=length, axis=1) / std
    return signal.T


class ColoredNoise:
    """Per-step standard-normal draws for the actor's `noise` argument, correlated in time within an
    episode (`beta` > 0). `reset()` at every episode start draws fresh sequences; an episode longer than
    `length` continues with new ones."""

    def __init__(self, beta: float, dims: int, length: int, seed: int | np.random.SeedSequence):
        self.beta, self.dims, self.length = float(beta), int(dims), max(int(length), 1)
        self.rng = np.random.default_rng(seed)
        self._sequence = np.empty((0, self.dims))
        self._position = 0

    def reset(self) -> None:
        self._sequence = colored_sequences(self.beta, self.dims, self.length, self.rng)
        self._position = 0

    def sample(self) -> np.ndarray:
        if self._position >= len(self._sequence):
            self.reset()
        eps = self._sequence[self._position]
        self._position += 1
        return eps

    def state_dict(self) -> dict:
        """Plain types and tensors only: checkpoints are read with torch.load(weights_only=True)."""
        return {
            "rng": self.rng.bit_generator.state,
            "sequence": torch.from_numpy(self._sequence.copy()),
            "position": self._position,
        }

    def load_state_dict(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]
        self._sequence = torch.as_tensor(state["sequence"]).numpy().astype(np.float64).reshape(-1, self.dims)
        self._position = int(state["position"])
