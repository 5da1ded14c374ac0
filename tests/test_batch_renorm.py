"""EnsembleBatchRenorm against sb3-contrib's BatchRenorm1d (the reference), member by member."""

from __future__ import annotations

import pytest
import torch

from bsn.policy.batch_renorm import EnsembleBatchRenorm

sb3_layers = pytest.importorskip("sb3_contrib.common.torch_layers")

N, FEATURES, BATCH = 2, 5, 64
WARMUP = 3


def _pair(warmup_steps: int = WARMUP):
    """bsn's layer for N members and N reference layers with the same (non-trivial) affine weights."""
    torch.manual_seed(0)
    ours = EnsembleBatchRenorm(N, FEATURES, momentum=0.1, eps=1e-3, warmup_steps=warmup_steps, r_max=3.0, d_max=5.0)
    refs = [sb3_layers.BatchRenorm1d(FEATURES, eps=1e-3, momentum=0.1, warmup_steps=warmup_steps) for _ in range(N)]
    with torch.no_grad():
        ours.scale.uniform_(0.5, 1.5)
        ours.bias.uniform_(-1, 1)
        for k, ref in enumerate(refs):
            ref.scale.copy_(ours.scale[k, 0])
            ref.bias.copy_(ours.bias[k, 0])
    return ours, refs


def _batches(count: int) -> list[torch.Tensor]:
    """Batches whose statistics drift, so the renorm corrections r and d leave 1 and 0 (and clip)."""
    g = torch.Generator().manual_seed(1)
    return [torch.randn(N, BATCH, FEATURES, generator=g) * (1 + 2 * i) + 3 * i for i in range(count)]


def _train_step(ours, refs, x):
    """One training pass of both; returns (ours, reference) outputs and their gradients wrt x."""
    x_ours = x.clone().requires_grad_(True)
    out, stats = ours(x_ours, train=True)
    ours.commit(stats)
    (out * torch.arange(FEATURES)).sum().backward()
    ref_outs, ref_grads = [], []
    for k, ref in enumerate(refs):
        ref.train()
        xk = x[k].clone().requires_grad_(True)
        yk = ref(xk)
        (yk * torch.arange(FEATURES)).sum().backward()
        ref_outs.append(yk.detach())
        ref_grads.append(xk.grad)
    return (out.detach(), x_ours.grad), (torch.stack(ref_outs), torch.stack(ref_grads))


def test_training_passes_match_the_reference_before_and_after_the_warm_up():
    ours, refs = _pair()
    for i, x in enumerate(_batches(WARMUP + 4)):
        (out, grad), (ref_out, ref_grad) = _train_step(ours, refs, x)
        torch.testing.assert_close(out, ref_out, rtol=1e-5, atol=1e-5, msg=f"output of pass {i}")
        torch.testing.assert_close(grad, ref_grad, rtol=1e-4, atol=1e-5, msg=f"input gradient of pass {i}")
        for k, ref in enumerate(refs):
            torch.testing.assert_close(ours.running_mean[k, 0], ref.ra_mean)
            torch.testing.assert_close(ours.running_var[k, 0], ref.ra_var)
            assert int(ours.steps) == int(ref.steps) == i + 1


def test_after_the_warm_up_the_running_statistics_change_the_output():
    """Past the warm-up the output is no longer plain batch norm: r and d correct it."""
    ours, refs = _pair()
    batches = _batches(WARMUP + 3)
    for x in batches[:-1]:
        _train_step(ours, refs, x)
    x = batches[-1]
    out, _ = ours(x, train=True)
    plain = EnsembleBatchRenorm(N, FEATURES, warmup_steps=10**9)
    plain.load_state_dict(ours.state_dict())
    plain_out, _ = plain(x, train=True)
    assert (out - plain_out).abs().max() > 1e-2


def test_evaluation_mode_uses_the_running_statistics_and_does_not_change_them():
    ours, refs = _pair()
    for x in _batches(WARMUP + 2):
        _train_step(ours, refs, x)
    before = {k: v.clone() for k, v in ours.state_dict().items()}
    x = torch.randn(N, 7, FEATURES)
    out = ours(x)
    for k, ref in enumerate(refs):
        ref.eval()
        torch.testing.assert_close(out[k], ref(x[k]).detach(), rtol=1e-5, atol=1e-5)
    for key, value in ours.state_dict().items():
        assert torch.equal(value, before[key]), key


def test_a_unit_dead_over_the_whole_batch_gives_finite_gradients():
    """A ReLU unit that is zero for every sample has variance 0; the layer must not turn that into NaN."""
    ours, _ = _pair(warmup_steps=0)
    ours.steps.fill_(1)  # past the warm-up: the renorm correction is in the graph
    x = torch.randn(N, BATCH, FEATURES).relu()
    x[:, :, 2] = 0.0
    x.requires_grad_(True)
    out, _ = ours(x, train=True)
    out.sum().backward()
    assert torch.isfinite(x.grad).all()
    assert torch.isfinite(ours.scale.grad).all() and torch.isfinite(ours.bias.grad).all()


def test_a_batch_far_from_the_running_statistics_is_clipped_by_r_max_and_d_max():
    """After the warm-up, a batch 50 standard deviations off (d clipped at d_max) and one 10 times as
    spread (r clipped at r_max) normalise as the reference does."""
    ours, refs = _pair()
    g = torch.Generator().manual_seed(3)
    warm = [torch.randn(N, BATCH, FEATURES, generator=g) for _ in range(WARMUP + 1)]
    far = [torch.randn(N, BATCH, FEATURES, generator=g) + 50.0, torch.randn(N, BATCH, FEATURES, generator=g) * 10.0]
    for x in warm + far:
        (out, grad), (ref_out, ref_grad) = _train_step(ours, refs, x)
        torch.testing.assert_close(out, ref_out, rtol=1e-5, atol=1e-4)
        torch.testing.assert_close(grad, ref_grad, rtol=1e-4, atol=1e-5)
    clipped = EnsembleBatchRenorm(N, FEATURES, momentum=0.1, warmup_steps=WARMUP, d_max=1e9, r_max=1e9)
    clipped.load_state_dict(ours.state_dict())
    x = torch.randn(N, BATCH, FEATURES, generator=g) + 50.0
    assert (clipped(x, train=True)[0] - ours(x, train=True)[0]).abs().max() > 1.0  # the bounds bind here


def test_the_running_statistics_and_the_pass_count_are_saved():
    keys = set(EnsembleBatchRenorm(N, FEATURES).state_dict())
    assert {"running_mean", "running_var", "steps", "scale", "bias"} <= keys
