import pytest

from bsn.errors import SpecError
from bsn.spec.models import TrainConfig, load_spec


def test_paper_preset_fills_only_unset_fields():
    paper = TrainConfig(preset="paper", reward_scale=5.0)
    assert paper.value_network and paper.entropy == "mean" and paper.alpha == 1.0
    assert paper.reward_scale == 5.0  # the spec's own value wins over the preset
    assert paper.random_steps == 0 and not paper.bootstrap_on_truncation
    assert paper.update_order == "actor_first"
    sac = TrainConfig()
    assert sac.alpha == "auto" and sac.entropy == "sum" and not sac.value_network
    assert sac.update_order == "critics_first"


def test_paper_preset_brings_the_authors_std_head_unless_the_spec_sets_one(write_spec):
    base = "name: h\nrobot: {env: Hopper-v5}\ntactics:\n  - {name: a, actuators: ['0..2']}\n"
    assert load_spec(write_spec(base + "train: {preset: paper}\n")).policy.std == "clamped"
    assert load_spec(write_spec(base + "train: {preset: paper}\npolicy: {std: log_std}\n")).policy.std == "log_std"
    assert load_spec(write_spec(base)).policy.std == "log_std"
    from bsn.spec import apply_overrides

    assert apply_overrides(load_spec(write_spec(base)), ["train.preset=paper"]).policy.std == "clamped"


def test_train_block_errors_have_positions(write_spec):
    path = write_spec(
        "name: h\nrobot: {env: Hopper-v5}\ntactics: [{name: a, actuators: [0]}]\ntrain:\n  gamma: 1.5\n  batch_size: many\n"
    )
    with pytest.raises(SpecError) as info:
        load_spec(path)
    by_path = {p.path: p for p in info.value.problems}
    assert by_path["train.gamma"].line == 5 and "less than or equal to 1" in by_path["train.gamma"].message
    assert by_path["train.batch_size"].line == 6 and "integer" in by_path["train.batch_size"].message


def test_tactic_names_must_be_identifiers(write_spec):
    path = write_spec("name: h\nrobot: {env: Hopper-v5}\ntactics:\n  - {name: 'left knee', actuators: [0]}\n")
    with pytest.raises(SpecError) as info:
        load_spec(path)
    (p,) = info.value.problems
    assert p.path == "tactics[0].name" and (p.line, p.col) == (4, 12)


def test_not_a_mapping(write_spec):
    with pytest.raises(SpecError, match="must be a YAML mapping"):
        load_spec(write_spec("- just\n- a list\n"))
