"""The YAML spec language: pydantic models and `load_spec`.

A spec names a robot, a set of tactics (groups of actuators) with parent edges,
policy network settings and a `train:` block. This layer only checks shape and
types; `bsn.graph.resolve` checks the spec against the real robot model.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PositiveInt,
    PrivateAttr,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)

from bsn.errors import Problem, SpecError
from bsn.spec.numbers import Number
from bsn.spec.tasks import TASK_MODELS, TaskSpec, task_params
from bsn.spec.yaml_source import SourceMap, load_yaml

SCHEMA_URL_HINT = "bsn-spec.schema.json"

Activation = Literal["relu", "tanh", "elu", "gelu", "silu"]

# An actuator selector: an index (int), an inclusive index range "i..j", an exact
# actuator/joint/tendon/site name, or a full-match regular expression.
Selector = StrictInt | StrictStr


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)


class RobotSource(_Strict):
    """Exactly one of `env`, `mjcf` or `urdf`. Paths are relative to the spec file. An `mjcf` or
    `urdf` robot trains with a `task` (bsn builds the environment from the model)."""

    env: str | None = Field(None, description="Gymnasium environment id, e.g. Hopper-v5.")
    kwargs: dict[str, Any] = Field(
        default_factory=dict,
        description="Keyword arguments for gymnasium.make (env only), e.g. xml_file. "
        "A relative xml_file is taken relative to the spec file when it exists there.",
    )
    mjcf: str | None = Field(None, description="Path to a MuJoCo MJCF (XML) model.")
    urdf: str | None = Field(None, description="Path to a URDF model.")
    task: TaskSpec | None = Field(
        None,
        description="What an mjcf or urdf robot learns, so it can be trained: 'walk' or 'reach', or a mapping "
        "with `name` and the task's parameters, e.g. {name: walk, forward_weight: 2}.",
    )

    @model_validator(mode="after")
    def _exactly_one(self) -> RobotSource:
        given = [k for k in ("env", "mjcf", "urdf") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "give exactly one of 'env', 'mjcf' or 'urdf'" + (f" (got {', '.join(given)})" if given else "")
            )
        if self.kwargs and self.env is None:
            raise ValueError("'kwargs' only applies to 'env'")
        if self.task is not None and self.env is not None:
            raise ValueError("'task' applies to an mjcf or urdf robot; a Gymnasium env brings its own")
        if isinstance(self.task, str):  # `task: walk` is the task with its defaults
            self.task = task_params(self.task)
        return self


class NetworkSettings(_Strict):
    """Per-tactic overrides of the global policy network settings."""

    hidden: list[PositiveInt] | None = Field(None, description="Hidden layer sizes of this tactic's MLP.")
    activation: Activation | None = Field(None, description="Activation of this tactic's MLP.")


class PolicySettings(_Strict):
    """How every tactic's sub-policy network is built."""

    hidden: list[PositiveInt] = Field([256, 256], description="Hidden layer sizes of each tactic's MLP.")
    activation: Activation = Field("relu", description="Hidden-layer activation.")
    trunk: Literal["separate", "shared"] = Field(
        "separate",
        description="'separate': one full MLP per tactic (the paper). 'shared': one observation "
        "encoder (`hidden`) shared by all tactics, with small per-tactic heads (`head_hidden`).",
    )
    head_hidden: list[PositiveInt] = Field([64], description="Per-tactic head sizes when trunk is 'shared'.")
    conditioning: Literal["parents", "ancestors"] = Field(
        "parents",
        description="Which actions a tactic sees besides the observation: its parents' (the paper) "
        "or all its ancestors'.",
    )
    log_std_min: Number = Field(-5.0, description="Lower clamp of each Gaussian's log standard deviation.")
    log_std_max: Number = Field(2.0, description="Upper clamp of each Gaussian's log standard deviation.")
    std: Literal["log_std", "clamped"] = Field(
        "log_std",
        description="How each Gaussian's spread is read off its network: 'log_std', a tanh-squashed log standard "
        "deviation in [log_std_min, log_std_max] (modern SAC); 'clamped', the standard deviation itself, a linear "
        "output clamped to [1e-6, 1] (the BSAC authors' code; `train.preset: paper` sets it).",
    )

    @model_validator(mode="after")
    def _check(self) -> PolicySettings:
        if not self.log_std_min < self.log_std_max:
            raise ValueError(f"log_std_min ({self.log_std_min}) must be below log_std_max ({self.log_std_max})")
        return self


class Tactic(_Strict):
    """One node of the strategy network: a sub-policy over some actuators."""

    name: str = Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", description="Unique identifier.")
    actuators: list[Selector] = Field(
        description="Actuators this tactic drives: indices, 'i..j' inclusive ranges, exact names "
        "(the actuator's own name or the joint/tendon/site it drives) or full-match regular "
        "expressions. They must be listed in the model's order, which is the order of this "
        "tactic's outputs."
    )
    parents: list[str] = Field(default_factory=list, description="Names of parent tactics; none = a root.")
    network: NetworkSettings | None = None
    description: str | None = None


# Values each preset gives to train fields that the spec leaves out.
TRAIN_PRESETS: dict[str, dict[str, Any]] = {
    "sac": {},
    # The authors' recipe (see docs): SAC-v1 value network, reward scale 2, fixed
    # temperature 1 with mean aggregation, no random warm-up, updates from 256 samples,
    # time-limit ends treated as terminal.
    "paper": {
        "algorithm": "sac",
        "value_network": True,
        "reward_scale": 2.0,
        "alpha": 1.0,
        "entropy": "mean",
        "random_steps": 0,
        "learning_starts": 256,
        "bootstrap_on_truncation": False,
        "update_order": "actor_first",
    },
}


# Values each algorithm gives to train fields that the spec leaves out (a preset's come first).
# CrossQ (Bhatt et al., ICLR 2024): lr 1e-3 and Adam beta1 0.5 for every optimiser (the paper's; sb3-contrib
# keeps the temperature's at 0.9), the actor and temperature stepped every third critic step; the critic
# width is bsn's CPU choice (README: CrossQ).
CROSSQ_CRITIC_WIDTH = 256
# The algorithm of a spec that names none (and whose preset brings none): CrossQ, since it beat SAC at
# equal wall-clock on Hopper-v5 and Humanoid-v5 (README: CrossQ). Runs from before the field existed are
# SAC runs (_FIELDS_ADDED_LATER), and the SAC study's specs name `algorithm: sac`.
DEFAULT_ALGORITHM = "crossq"
ALGORITHM_DEFAULTS: dict[str, dict[str, Any]] = {
    "sac": {},
    "crossq": {
        "actor_lr": 1e-3,
        "critic_lr": 1e-3,
        "alpha_lr": 1e-3,
        "adam_betas": [0.5, 0.999],
        "policy_delay": 3,
        "critic_hidden": [CROSSQ_CRITIC_WIDTH, CROSSQ_CRITIC_WIDTH],
    },
}

# Fields added after runs were committed, with the value every run before them had: a run's
# identity (`TrainConfig.identity`) leaves them out at that value, so its spec hash stays the same.
_FIELDS_ADDED_LATER: dict[str, Any] = {
    "algorithm": "sac",
    "adam_betas": [0.9, 0.999],
    "policy_delay": 1,
    "exploration_noise_beta": 0.0,
}


def as_it_ran(train: dict[str, Any]) -> dict[str, Any]:
    """A run's resolved train values (config.json) as they ran: a field added since the run was made
    takes the value every run had before it (SAC, not today's default algorithm)."""
    return {**_FIELDS_ADDED_LATER, **train}


class BatchRenormSettings(_Strict):
    """CrossQ's batch renormalization in the critics (sb3-contrib's BatchRenorm1d defaults)."""

    momentum: Number = Field(0.01, gt=0, le=1, description="Rate at which the running statistics follow the batches'.")
    eps: Number = Field(1e-3, gt=0, description="Added to the variance before its square root.")
    warmup_steps: Annotated[int, Field(ge=0)] = Field(
        100_000,
        description="Gradient steps of plain batch normalisation before the running statistics correct the batch's.",
    )
    r_max: Number = Field(3.0, ge=1, description="Bound of the scale correction r, in [1/r_max, r_max].")
    d_max: Number = Field(5.0, ge=0, description="Bound of the shift correction d, in [-d_max, d_max].")


Beta = Annotated[Number, Field(ge=0, lt=1)]


# Policy defaults a train preset brings (the authors' actor head for `paper`).
PRESET_POLICY: dict[str, dict[str, Any]] = {"paper": {"std": "clamped"}}


class TrainConfig(_Strict):
    """Trainer hyperparameters. The default algorithm is CrossQ; `algorithm: sac` gives modern SAC and
    `preset: paper` the authors' SAC recipe."""

    preset: Literal["sac", "paper"] = Field("sac", description="Default values to start from.")
    algorithm: Literal["sac", "crossq"] = Field(
        DEFAULT_ALGORITHM,
        description="'crossq' (the default; `preset: paper` brings 'sac'): CrossQ (Bhatt et al. 2024): "
        "batch-renormalised critics, no target networks, one critic pass over (s, a) and (s', a') together, "
        "the actor and temperature stepped every `policy_delay` critic steps; it sets the defaults "
        "of actor_lr, critic_lr, alpha_lr (1e-3), adam_betas ([0.5, 0.999]), policy_delay (3) and "
        f"critic_hidden ([{CROSSQ_CRITIC_WIDTH}, {CROSSQ_CRITIC_WIDTH}]); fields you set win. 'sac': soft "
        "actor-critic with target Q networks (the BSAC paper's learner, and docs/results.md's study).",
    )
    total_steps: PositiveInt = Field(1_000_000, description="Environment steps to train for.")
    random_steps: Annotated[int, Field(ge=0)] = Field(
        5_000, description="Steps of uniformly random actions before the policy acts."
    )
    exploration_noise_beta: Number = Field(
        0.0,
        ge=0,
        le=2,
        description="Colour of the actor's exploration noise in time (bsn/training/exploration.py): 0 white, "
        "independent draws at every step (SAC's); 1 pink, 2 red: each action's noise drawn for a whole "
        "episode with power 1/f^beta, so that a joint keeps being pushed the same way for many steps "
        "(Eberhard et al. 2023). The policy's log-probabilities and the update do not change.",
    )
    learning_starts: Annotated[int, Field(ge=1)] = Field(
        5_000, description="Transitions collected before gradient updates begin."
    )
    batch_size: PositiveInt = 256
    buffer_size: PositiveInt = Field(1_000_000, description="Replay buffer capacity (transitions).")
    gamma: Number = Field(0.99, gt=0, le=1, description="Discount factor.")
    tau: Number = Field(0.005, gt=0, le=1, description="Polyak averaging rate of the target networks.")
    actor_lr: Number = Field(3e-4, gt=0)
    critic_lr: Number = Field(3e-4, gt=0)
    alpha_lr: Number = Field(3e-4, gt=0)
    utd_ratio: PositiveInt = Field(1, description="Gradient updates per environment step.")
    adam_betas: tuple[Beta, Beta] = Field((0.9, 0.999), description="Adam's (beta1, beta2) for every optimiser.")
    policy_delay: PositiveInt = Field(
        1,
        description="Critic steps per actor and temperature step (the k-th update steps the actor when k % delay == 0).",
    )
    batch_renorm: BatchRenormSettings = Field(
        default_factory=BatchRenormSettings, description="The critics' batch renormalization (algorithm crossq)."
    )
    precision: Literal["auto", "float32", "bfloat16"] = Field(
        "auto",
        description="Precision of the wide matrix products of the update (layers at least 64 wide on both "
        "sides: hidden-to-hidden, and a shared encoder's features with the heads reading them). 'bfloat16' "
        "runs them on bf16 matrix units; weights, optimiser state, layers on observations and actions, "
        "outputs and losses stay float32. 'auto': bfloat16 where the hardware has native bf16 (a CPU with "
        "AMX or AVX512-BF16, a CUDA GPU with bf16) and the update is compiled, float32 elsewhere; an "
        "explicit 'bfloat16' where bf16 is emulated warns (about 15x slower updates). Acting, evaluation "
        "and export are always float32.",
    )
    compile: bool | Literal["auto"] = Field(
        "auto",
        description="Compile the whole update (critic step, actor and temperature step, target update) "
        "into one graph with torch.compile: ~1.4-2x faster updates after a one-off compilation at the "
        "first update (seconds with a warm Inductor cache, up to ~40 s cold). Same arithmetic and random "
        "draws as eager mode, up to float rounding. 'auto': compile when the run does at least 20,000 "
        "updates (enough to repay the compilation) and a compiler is there; eager otherwise.",
    )
    device: Literal["auto", "cpu", "cuda"] = Field(
        "auto",
        description="Where the networks, the replay buffer and the update run ('auto': cuda when a GPU is "
        "usable, else cpu). The environment always steps on the CPU.",
    )
    entropy: Literal["sum", "mean"] = Field(
        "sum",
        description="How node log-probs form the entropy term: 'sum' is the exact joint "
        "log pi; 'mean' divides by the number of tactics (the paper's alpha/m).",
    )
    temperature: Literal["shared", "per_node"] = Field(
        "shared",
        description="One temperature with target entropy -|A|, or one per tactic with -|A_i|.",
    )
    alpha: Annotated[Number, Field(gt=0)] | Literal["auto"] = Field(
        "auto", description="'auto' tunes the temperature; a positive number fixes it."
    )
    init_alpha: Number = Field(1.0, gt=0, description="Initial temperature when alpha is 'auto'.")
    target_entropy_scale: Number = Field(1.0, description="Target entropy is -scale * action dimension.")
    critic_hidden: list[PositiveInt] = Field([256, 256], description="Hidden sizes of each Q network.")
    value_network: bool = Field(False, description="Use a V network and target V (SAC v1, the paper).")
    reward_scale: Number = Field(1.0, gt=0, description="Rewards are multiplied by this in the targets.")
    bootstrap_on_truncation: bool = Field(
        True, description="Bootstrap from the next state when an episode is cut by a time limit."
    )
    update_order: Literal["critics_first", "actor_first"] = Field(
        "critics_first",
        description="'critics_first': the critics' step, then the actor's against the updated critics (SAC). "
        "'actor_first': the actor's step first, every target taken before either step (the authors' code: V, "
        "then the actor, then Q).",
    )
    eval_every: PositiveInt = Field(5_000, description="Environment steps between evaluations.")
    eval_episodes: PositiveInt = Field(10, description="Deterministic episodes per evaluation.")
    log_every: PositiveInt = Field(1_000, description="Environment steps between rows of metrics.csv.")
    checkpoint_every: PositiveInt = Field(25_000, description="Environment steps between checkpoints.")
    save_buffer: bool = Field(True, description="Keep the replay buffer in checkpoints (exact resume).")

    @model_validator(mode="wrap")
    @classmethod
    def _apply_preset(cls, data: Any, handler) -> Any:
        """The preset's and the algorithm's defaults fill the fields the data leaves out; they do not
        count as set (`model_fields_set` stays what was written), so an override of `preset` or
        `algorithm` (`--set`) brings the new one's defaults instead of keeping the old one's."""
        if not isinstance(data, dict):
            return handler(data)
        preset = data.get("preset", "sac")
        preset_defaults = TRAIN_PRESETS.get(preset, {}) if isinstance(preset, str) else {}
        algorithm = data.get("algorithm", preset_defaults.get("algorithm", DEFAULT_ALGORITHM))
        algorithm_defaults = ALGORITHM_DEFAULTS.get(algorithm, {}) if isinstance(algorithm, str) else {}
        model = handler({**preset_defaults, **algorithm_defaults, **data})
        object.__setattr__(model, "__pydantic_fields_set__", set(data) & set(cls.model_fields))
        return model

    @model_validator(mode="after")
    def _check(self) -> TrainConfig:
        if self.learning_starts < self.batch_size and self.learning_starts > 0:
            raise ValueError("learning_starts must be at least batch_size")
        if self.buffer_size < self.batch_size:
            raise ValueError(f"buffer_size ({self.buffer_size}) must hold at least one batch ({self.batch_size})")
        if self.algorithm == "crossq":
            # crossq is also the default, so each message says how to ask for SAC instead.
            if self.preset == "paper" or self.value_network:
                raise ValueError(
                    "algorithm crossq (the default) has no V network: it cannot take preset paper or "
                    "value_network (write algorithm: sac for SAC's)"
                )
            if self.update_order != "critics_first":
                raise ValueError(
                    "algorithm crossq (the default) steps the critics first: update_order must be critics_first "
                    "(write algorithm: sac for SAC's actor_first)"
                )
        return self

    def identity(self) -> dict[str, Any]:
        """The fields that make two runs the same run (`bsn compare`'s spec hash): all but the device,
        and the fields added since runs were committed while they hold the value those runs had."""
        fields = self.model_dump(mode="json", exclude={"device"})
        for name, old in _FIELDS_ADDED_LATER.items():
            if fields[name] == old:
                del fields[name]
        if self.algorithm == "sac":
            del fields["batch_renorm"]  # SAC's critics have none
        return fields


class Spec(_Strict):
    """A whole BSN spec file."""

    # It names the run's folder: one plain file-name component (no '.', '..' or '/'), of a length any
    # file system takes.
    name: StrictStr = Field(
        description="Spec identifier, used for run folders: letters, digits, '_', '.' and '-', not starting with "
        "'.' or '-', at most 100 characters.",
    )
    description: str | None = None
    robot: RobotSource
    policy: PolicySettings = Field(default_factory=PolicySettings)
    tactics: list[Tactic] = Field(min_length=1)
    train: TrainConfig = Field(default_factory=TrainConfig)

    @field_validator("name")
    @classmethod
    def _plain_name(cls, name: str) -> str:
        if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}", name):
            raise ValueError(
                f"{name!r} cannot name a run folder: use letters, digits, '_', '.' and '-', not starting with "
                "'.' or '-', at most 100 characters"
            )
        return name

    _source: SourceMap | None = PrivateAttr(None)
    _path: Path | None = PrivateAttr(None)

    @model_validator(mode="before")
    @classmethod
    def _apply_policy_preset(cls, data: Any) -> Any:
        """`train.preset` also chooses the policy defaults it names (PRESET_POLICY); set fields win."""
        if isinstance(data, dict) and isinstance(data.get("train"), dict):
            preset_policy = PRESET_POLICY.get(data["train"].get("preset", "sac"), {})
            policy = data.get("policy", {})
            if preset_policy and isinstance(policy, dict):
                data = {**data, "policy": {**preset_policy, **policy}}
        return data

    @property
    def source(self) -> SourceMap:
        """Positions of the spec's values (an empty map for specs built in Python)."""
        return self._source or SourceMap(str(self._path or "<spec>"))

    @property
    def base_dir(self) -> Path:
        """Folder that relative paths in the spec are taken from."""
        return self._path.parent if self._path else Path.cwd()

    def resolve_path(self, relative: str) -> Path:
        path = Path(relative).expanduser()
        return path if path.is_absolute() else self.base_dir / path

    def with_train(self, train: TrainConfig) -> Spec:
        """A copy with another train block, keeping where the spec came from (positions, folder)."""
        return self._copy_with(train=train)

    def with_policy(self, policy: PolicySettings) -> Spec:
        """A copy with another policy block, keeping where the spec came from."""
        return self._copy_with(policy=policy)

    def _copy_with(self, **fields) -> Spec:
        new = self.model_copy(update=fields)
        new._source, new._path = self._source, self._path
        return new

    def env_kwargs(self) -> dict[str, Any]:
        """gymnasium.make kwargs, with a relative `xml_file` found next to the spec taken from there."""
        kwargs = dict(self.robot.kwargs)
        xml = kwargs.get("xml_file")
        if isinstance(xml, str) and self.resolve_path(xml).is_file():
            kwargs["xml_file"] = str(self.resolve_path(xml).resolve())
        return kwargs


def _problems_from_validation(exc: ValidationError, source: SourceMap) -> list[Problem]:
    problems = []
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        kind = err["type"]
        message = err["msg"]
        if kind == "extra_forbidden":
            parent = loc[:-1]
            message = f"unknown key {loc[-1]!r}"
            allowed = _allowed_keys(parent)
            if allowed:
                message += f"; allowed here: {', '.join(allowed)}"
            problems.append(source.problem(without_union_tags(loc), message, key=True))
            continue
        if kind == "missing":
            problems.append(source.problem(loc[:-1], f"missing required key {loc[-1]!r}"))
            continue
        # Unions add the member tried to the location ("int", "literal['auto']"); drop it and
        # report the alternatives of one value together.
        loc = without_union_tags(loc)
        message = message.removeprefix("Value error, ")
        if "input" in err and kind not in {"value_error"}:
            message += f" (got {err['input']!r})"
        problems.append(source.problem(loc, message))
    merged: dict[tuple, Problem] = {}
    for p in problems:
        key = (p.line, p.col, p.path)
        if key in merged:
            first = merged[key]
            merged[key] = Problem(p.file, p.line, p.col, p.path, f"{first.message}; or {p.message}")
        else:
            merged[key] = p
    return list(merged.values())


# Union members pydantic adds to error locations: plain types, and the tags of `robot.task`.
_UNION_TAGS = {"int", "str", "float", "bool", "constrained-float", "by_name", *TASK_MODELS}


def without_union_tags(loc: tuple) -> tuple:
    """An error location without the union members pydantic adds to it."""
    return tuple(p for p in loc if not (isinstance(p, str) and (p in _UNION_TAGS or "[" in p)))


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The pydantic model inside an annotation such as `Tactic`, `list[Tactic]` or `NetworkSettings | None`."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _allowed_keys(parent: tuple) -> list[str]:
    """Field names allowed at a path, for 'unknown key' messages."""
    model: type[BaseModel] | None = Spec
    for part in parent:
        if isinstance(part, int):
            continue
        if part in TASK_MODELS and part not in model.model_fields:  # the tag of robot.task's member
            model = TASK_MODELS[part]
            continue
        field = model.model_fields.get(part)
        model = _model_in(field.annotation) if field is not None else None
        if model is None:
            return []
    return list(model.model_fields)


def spec_from_data(data: Any, source: SourceMap, path: Path | None = None) -> Spec:
    """Validate already-loaded data; raise SpecError with positioned problems."""
    if not isinstance(data, dict):
        raise SpecError([source.problem((), "a spec must be a YAML mapping (key: value pairs)")])
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(_problems_from_validation(exc, source)) from None
    spec._source = source
    spec._path = path
    return spec


def load_spec(path: str | Path) -> Spec:
    """Read and schema-check a spec file. Raises SpecError listing every problem."""
    path = Path(path)
    data, source = load_yaml(path)
    return spec_from_data(data, source, path.resolve())


def json_schema() -> dict:
    """JSON Schema of the spec language, for editors (yaml-language-server)."""
    schema = Spec.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "bsn spec"
    return schema
