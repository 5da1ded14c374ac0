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


def _problems(write_spec, text: str) -> dict[str, str]:
    with pytest.raises(SpecError) as info:
        load_spec(write_spec(text))
    return {p.path: p.message for p in info.value.problems}


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("control_dt", "1.0e9", "less than or equal to 1"),
        ("timestep", "1.0e-12", "greater than or equal to 0.0001"),
        ("forward_weight", ".nan", "finite number"),
        ("forward_weight", '"2"', "valid number"),  # not coerced from a string
        ("healthy_reward", "true", "valid number"),  # nor from a boolean
        ("healthy_z", "[-1, -0.5]", "greater than or equal to 0"),
        ("healthy_z", "[true, 2]", "valid number"),
        ("stiffness", "0", "greater than 0"),
        ("default_pose", "{hip: .inf}", "finite number"),
    ],
)
def test_task_values_are_refused_where_they_enter(write_spec, field, value, message):
    text = (
        "name: q\n"
        f"robot: {{urdf: q.urdf, task: {{name: walk, {field}: {value}}}}}\n"
        "tactics:\n  - {name: a, actuators: ['.*']}\n"
    )
    problems = _problems(write_spec, text)
    paths = [p for p in problems if p.startswith(f"robot.task.{field}")]
    assert paths and all(message in problems[p] for p in paths), problems


@pytest.mark.parametrize(
    "block, message",
    [
        ("train: {alpha: -1}", "greater than 0"),
        ("train: {alpha: .nan}", "finite number"),
        ("train: {actor_lr: .inf}", "finite number"),
        ("train: {gamma: '0.9'}", "valid number"),
        (
            "train: {buffer_size: 100, batch_size: 256, learning_starts: 300}",
            "buffer_size (100) must hold at least one batch",
        ),
        ("policy: {log_std_min: 3, log_std_max: 1}", "log_std_min (3.0) must be below log_std_max (1.0)"),
    ],
)
def test_train_and_policy_values_are_refused_where_they_enter(write_spec, block, message):
    problems = _problems(
        write_spec, f"name: h\nrobot: {{env: Hopper-v5}}\ntactics: [{{name: a, actuators: [0]}}]\n{block}\n"
    )
    assert any(message in m for m in problems.values()), problems


def test_yaml_1_2_floats_are_numbers(write_spec):
    spec = load_spec(
        write_spec(
            "name: h\nrobot: {env: Hopper-v5}\ntactics: [{name: a, actuators: ['0..2']}]\ntrain: {actor_lr: 1e-3, alpha: 2e-1}\n"
        )
    )
    assert spec.train.actor_lr == 1e-3 and spec.train.alpha == 0.2


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "-x", "a/b", "x" * 101, ""])
def test_a_spec_name_must_be_one_plain_folder_name(write_spec, name):
    problems = _problems(
        write_spec, f"name: {name!r}\nrobot: {{env: Hopper-v5}}\ntactics: [{{name: a, actuators: [0]}}]\n"
    )
    assert "cannot name a run folder" in problems["name"]


def test_a_spec_that_names_no_algorithm_trains_with_crossq_and_the_paper_preset_with_sac(write_spec):
    from bsn.spec.models import TrainConfig

    base = "name: h\nrobot: {env: Hopper-v5}\ntactics: [{name: a, actuators: ['0..2']}]\n"
    default = load_spec(write_spec(base)).train
    assert default.algorithm == "crossq" and (default.critic_lr, default.policy_delay) == (1e-3, 3)
    assert TrainConfig().algorithm == "crossq"  # a Spec built in Python, not from YAML, too
    paper = load_spec(write_spec(base + "train: {preset: paper}\n")).train
    assert paper.algorithm == "sac" and paper.value_network and paper.critic_lr == 3e-4
    sac = load_spec(write_spec(base + "train: {algorithm: sac}\n")).train
    assert (sac.critic_lr, sac.policy_delay, tuple(sac.adam_betas)) == (3e-4, 1, (0.9, 0.999))
    # A SAC-only field under the default algorithm: the message says how to ask for SAC.
    with pytest.raises(SpecError, match="crossq \\(the default\\).*write algorithm: sac"):
        load_spec(write_spec(base + "train: {value_network: true}\n"))


def test_a_run_made_before_the_algorithm_field_existed_reads_back_as_the_sac_run_it_was(tmp_path):
    from bsn.spec.models import Spec
    from bsn.storage.run_dir import RunDir, write_json

    old = Spec.model_validate(
        {"name": "h", "robot": {"env": "Hopper-v5"}, "tactics": [{"name": "a", "actuators": ["0..2"]}]}
    ).model_dump(mode="json")
    old["train"].update(algorithm="sac", critic_lr=3e-4, actor_lr=3e-4, alpha_lr=3e-4, policy_delay=1)
    for field in ("algorithm", "adam_betas", "policy_delay", "batch_renorm"):  # what an early run's config lacks
        old["train"].pop(field)
    (tmp_path / "run").mkdir()
    write_json(tmp_path / "run" / "config.json", {"spec": old, "spec_dir": str(tmp_path)})
    spec, _ = RunDir(tmp_path / "run").spec()
    assert (
        spec.train.algorithm == "sac" and spec.train.policy_delay == 1 and tuple(spec.train.adam_betas) == (0.9, 0.999)
    )


def test_crossq_defaults_and_an_override_of_the_algorithm_brings_the_new_ones(write_spec):
    from bsn.spec import apply_overrides
    from bsn.spec.models import CROSSQ_CRITIC_WIDTH

    base = "name: h\nrobot: {env: Hopper-v5}\ntactics: [{name: a, actuators: ['0..2']}]\n"
    crossq = load_spec(write_spec(base + "train: {algorithm: crossq, gamma: 0.98}\n"))
    cfg = crossq.train
    assert (cfg.actor_lr, cfg.critic_lr, cfg.alpha_lr, tuple(cfg.adam_betas), cfg.policy_delay) == (
        1e-3,
        1e-3,
        1e-3,
        (0.5, 0.999),
        3,
    )
    assert cfg.critic_hidden == [CROSSQ_CRITIC_WIDTH] * 2 == [256, 256]
    renorm = cfg.batch_renorm
    assert (renorm.momentum, renorm.eps, renorm.warmup_steps, renorm.r_max, renorm.d_max) == (0.01, 1e-3, 100_000, 3, 5)
    # Defaults an algorithm or preset brought do not count as written: overriding it brings the new one's.
    sac = apply_overrides(crossq, ["train.algorithm=sac"]).train
    assert (sac.actor_lr, tuple(sac.adam_betas), sac.policy_delay, sac.critic_hidden) == (
        3e-4,
        (0.9, 0.999),
        1,
        [256, 256],
    )
    assert sac.gamma == 0.98  # what the spec wrote stays
    paper = load_spec(write_spec(base + "train: {preset: paper}\n", "paper.yaml"))
    assert not apply_overrides(paper, ["train.preset=sac"]).train.value_network


def test_an_override_reads_numbers_as_a_spec_file_does(write_spec):
    from bsn.spec import apply_overrides

    base = "name: h\nrobot: {env: Hopper-v5}\ntactics: [{name: a, actuators: ['0..2']}]\n"
    in_file = load_spec(write_spec(base + "train: {critic_lr: 3e-4, tau: 1E-2}\n")).train
    overridden = apply_overrides(load_spec(write_spec(base, "ok.yaml")), ["train.critic_lr=3e-4", "train.tau=1E-2"])
    assert (in_file.critic_lr, in_file.tau) == (overridden.train.critic_lr, overridden.train.tau) == (3e-4, 1e-2)


def test_a_bad_override_is_worded_as_validate_words_the_same_value_in_a_file(write_spec):
    from bsn.spec import apply_overrides
    from bsn.spec.overrides import OverrideError

    base = "name: h\nrobot: {env: Hopper-v5}\ntactics: [{name: a, actuators: ['0..2']}]\n"
    with pytest.raises(SpecError) as in_file:
        load_spec(write_spec(base + "train: {alpha: -1}\n"))
    with pytest.raises(OverrideError) as overridden:
        apply_overrides(load_spec(write_spec(base, "ok.yaml")), ["train.alpha=-1", "train.gamma=2"])
    alpha = "train.alpha: Input should be greater than 0 (got -1); or Input should be 'auto' (got -1)"
    assert alpha in str(in_file.value)
    assert str(overridden.value) == f"train.gamma: Input should be less than or equal to 1 (got 2); {alpha}"
