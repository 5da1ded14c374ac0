"""Two algorithms at equal wall-clock: the dearer one read at S / cost_ratio, never later."""

import numpy as np
import pytest

from bsn.study.equal_cost import equal_cost, table
from bsn.study.report import Curves

STEPS = np.arange(5_000, 100_001, 5_000)


def curves(cheap_per_step: float, dear_per_step: float, dear_seeds: int = 3) -> Curves:
    """Returns growing linearly in steps: the dear algorithm learns `dear_per_step / cheap_per_step`
    times faster per sample. Seeds differ by a constant offset so their mean is the middle one."""
    offsets = np.array([-10.0, 0.0, 10.0])
    return Curves(
        "Toy-v0",
        {"sac": STEPS, "crossq": STEPS},
        {
            "sac": cheap_per_step * STEPS[None, :] + offsets[:, None],
            "crossq": dear_per_step * STEPS[None, :] + offsets[:dear_seeds, None],
        },
    )


def test_twice_as_fast_per_sample_at_twice_the_cost_is_level():
    final, late = equal_cost(curves(0.01, 0.02), "sac", "crossq", cost_ratio=2.0)
    assert (final.cheap_where, final.dear_where) == ("100,000", "50,000")
    assert final.cheap.mean() == pytest.approx(1_000) and final.dear.mean() == pytest.approx(1_000)
    assert final.comparison.difference == pytest.approx(0.0)
    # The late window is the cheap one's (80k, 100k] against the dear one's (40k, 50k].
    assert late.dear_where == "average of (40,000, 50,000]"
    assert late.cheap.mean() == pytest.approx(0.01 * np.mean([85_000, 90_000, 95_000, 100_000]))
    assert late.dear.mean() == pytest.approx(0.02 * np.mean([45_000, 50_000]))


def test_a_ratio_between_evaluations_reads_the_dear_one_at_the_evaluation_before_not_after():
    final, _ = equal_cost(curves(0.01, 0.02), "sac", "crossq", cost_ratio=1.9)  # 100k / 1.9 = 52,631
    assert final.dear_where == "50,000"
    assert final.dear.mean() == pytest.approx(1_000)  # not 1,100 (55k), which it had not reached


def test_a_dearer_step_turns_a_per_sample_lead_into_a_loss():
    final, _ = equal_cost(curves(0.01, 0.02), "sac", "crossq", cost_ratio=4.0)
    assert final.dear_where == "25,000"
    assert final.comparison.difference == pytest.approx(500 - 1_000)
    assert final.comparison.improvement == pytest.approx(0.0)


def test_a_ratio_too_large_for_any_evaluation_leaves_the_rows_out_and_bad_labels_are_named():
    assert equal_cost(curves(0.01, 0.02), "sac", "crossq", cost_ratio=100.0) == []
    with pytest.raises(ValueError, match="no evaluations of 'crossq-w512'"):
        equal_cost(curves(0.01, 0.02), "sac", "crossq-w512", cost_ratio=2.0)
    with pytest.raises(ValueError, match="no evaluations of 'crossq-w512'"):
        table(curves(0.01, 0.02), "sac", "crossq-w512", cost_ratio=2.0)
    for ratio in (0.0, 0.84):  # below 1 the labels are the wrong way round
        with pytest.raises(ValueError, match="at least 1: got"):
            equal_cost(curves(0.01, 0.02), "sac", "crossq", cost_ratio=ratio)


def test_a_dear_run_cut_short_moves_the_comparison_back_instead_of_setting_300k_against_60k():
    long_steps = np.arange(5_000, 300_001, 5_000)
    short = Curves(
        "Toy-v0",
        {"sac": long_steps, "crossq": STEPS[:12]},  # crossq stopped at 60k
        {"sac": 0.01 * long_steps[None, :].repeat(3, 0), "crossq": 0.02 * STEPS[None, :12].repeat(3, 0)},
    )
    final, late = equal_cost(short, "sac", "crossq", cost_ratio=1.19)
    # 60k of crossq match 71.4k of SAC: the last SAC evaluation there is 70k, and crossq's at 70k / 1.19 is 55k.
    assert (final.cheap_where, final.dear_where) == ("70,000", "55,000")
    assert final.cheap.mean() == pytest.approx(700) and final.dear.mean() == pytest.approx(1_100)
    assert late.cheap_where == "average of (56,000, 70,000]"


def test_the_table_names_the_ratio_and_the_seeds_of_each():
    text = table(curves(0.01, 0.02, dear_seeds=2), "sac", "crossq", cost_ratio=2.0)
    assert "crossq costs 2.00x sac per step" in text and "sac, 3 seeds" in text and "crossq, 2 seeds" in text
    assert "| 100,000 | 1,000 | 50,000 | 995 |" in text  # two dear seeds: offsets -10 and 0
