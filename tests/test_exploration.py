"""Colored exploration noise: unit-variance Gaussian draws whose spectrum falls as 1/f^beta."""

import numpy as np
import pytest

from bsn.training.exploration import ColoredNoise, colored_sequences


@pytest.mark.parametrize("length", [1000, 999])
@pytest.mark.parametrize("beta", [0.0, 1.0, 2.0])
def test_every_step_is_a_standard_normal_draw(beta, length):
    """The policy's log-probability assumes eps ~ N(0, 1) at each step: the mean and the variance
    across sequences are 0 and 1 at every step, not only on average over time."""
    x = colored_sequences(beta, 4000, length, np.random.default_rng(0))
    assert x.shape == (length, 4000)
    per_step_var = x.var(axis=1)
    assert abs(per_step_var.mean() - 1) < 0.04  # red noise: few low frequencies carry the power, ~0.01 sd
    assert np.abs(per_step_var - 1).max() < 0.15  # 4,000 draws per step: sampling error ~0.02 sd
    assert np.abs(x.mean(axis=1)).max() < 0.08
    # Gaussian: the fourth moment is 3
    assert abs((x**4).mean() - 3) < 0.1


class _UnitCoefficients:
    """A stand-in generator for colored_sequences's two draws (real parts, then imaginary parts): the identity
    for one of them and zeros for the other. Output column k is then the response to one unit coefficient,
    and the sum of the squared responses to every real and every imaginary unit is the exact variance of x_t
    under Gaussian coefficients: no sampling error."""

    def __init__(self, unit_draw: int):
        self.unit_draw, self.calls = unit_draw, 0

    def standard_normal(self, shape):
        self.calls += 1
        return np.eye(*shape) if self.calls == self.unit_draw else np.zeros(shape)


@pytest.mark.parametrize("length", [2, 3, 4, 7, 8, 999, 1000])
@pytest.mark.parametrize("beta", [0.0, 1.0, 2.0])
def test_the_normalisation_makes_every_steps_variance_exactly_one(beta, length):
    n = length // 2 + 1  # rfft coefficients, one per output column under the identity
    from_real = colored_sequences(beta, n, length, _UnitCoefficients(unit_draw=1))
    from_imag = colored_sequences(beta, n, length, _UnitCoefficients(unit_draw=2))
    variance = np.sum(from_real**2, axis=1) + np.sum(from_imag**2, axis=1)
    assert variance == pytest.approx(np.ones(length), rel=1e-12)


@pytest.mark.parametrize("beta", [0.0, 1.0, 2.0])
def test_the_power_spectrum_falls_as_one_over_f_to_the_beta(beta):
    x = colored_sequences(beta, 2000, 512, np.random.default_rng(1))
    power = (np.abs(np.fft.rfft(x, axis=0)) ** 2).mean(axis=1)
    freqs = np.fft.rfftfreq(512)
    band = slice(2, 200)  # away from the DC bin (given the lowest frequency's power) and Nyquist
    slope = np.polyfit(np.log(freqs[band]), np.log(power[band]), 1)[0]
    assert slope == pytest.approx(-beta, abs=0.1)


def test_correlation_between_consecutive_steps_grows_with_beta():
    rng = np.random.default_rng(2)

    def lag1(beta):
        x = colored_sequences(beta, 500, 1000, rng)
        return float(np.mean([np.corrcoef(x[:-1, i], x[1:, i])[0, 1] for i in range(500)]))

    white, pink, red = lag1(0.0), lag1(1.0), lag1(2.0)
    assert abs(white) < 0.02
    assert 0.5 < pink < 0.9 < red


def test_reset_draws_new_sequences_and_a_long_episode_continues_with_new_ones():
    noise = ColoredNoise(1.0, dims=3, length=5, seed=0)
    first = np.array([noise.sample() for _ in range(5)])
    after = np.array([noise.sample() for _ in range(5)])  # past the length: fresh sequences, no error
    assert first.shape == after.shape == (5, 3) and not np.allclose(first, after)
    noise.reset()
    again = np.array([noise.sample() for _ in range(5)])
    assert not np.allclose(again, first) and not np.allclose(again, after)


def test_a_restored_state_continues_with_the_same_draws():
    noise = ColoredNoise(2.0, dims=2, length=7, seed=3)
    for _ in range(4):
        noise.sample()
    saved = noise.state_dict()
    expected = [noise.sample() for _ in range(10)]  # the rest of this sequence, then the next one
    restored = ColoredNoise(2.0, dims=2, length=7, seed=99)
    restored.load_state_dict(saved)
    assert np.array_equal(np.array([restored.sample() for _ in range(10)]), np.array(expected))
