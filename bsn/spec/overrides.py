"""`--set train.KEY=VALUE` overrides: a spec with some train fields replaced, checked like the spec."""

from __future__ import annotations

from typing import Any

import yaml
from pydantic import ValidationError

from bsn.errors import BsnError
from bsn.spec.models import PRESET_POLICY, PolicySettings, Spec, TrainConfig, without_union_tags
from bsn.spec.yaml_source import load_value


class OverrideError(BsnError, ValueError):
    """An override names an unknown field, is not KEY=VALUE, or gives an invalid value."""


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """'train.KEY=VALUE' strings -> {KEY: value}; values are read as YAML (1e-3, true, [64, 64])."""
    parsed = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.startswith("train.") or len(key) <= 6:
            raise OverrideError(f"--set {item!r}: expected train.KEY=VALUE")
        try:
            parsed[key[6:]] = load_value(value) if value else value
        except yaml.YAMLError:
            raise OverrideError(f"--set {item!r}: the value is not valid YAML") from None
    return parsed


def _describe(errors: list[dict]) -> str:
    """'train.KEY: message' per field, as `bsn validate` words them: a union's alternatives for one
    value joined by "or", each with the value it got (a check of the whole block has no key)."""
    by_field: dict[str, list[str]] = {}
    for error in errors:
        where = ".".join(["train", *map(str, without_union_tags(tuple(error["loc"])))])
        message = error["msg"].removeprefix("Value error, ")
        if "input" in error and error["type"] != "value_error":
            message += f" (got {error['input']!r})"
        by_field.setdefault(where, []).append(message)
    return "; ".join(f"{where}: {'; or '.join(messages)}" for where, messages in by_field.items())


def apply_overrides(spec: Spec, overrides: dict[str, Any] | list[str] | None) -> Spec:
    """A copy of `spec` with train fields replaced; list items are 'train.KEY=VALUE' strings.
    Fields the spec set itself and fields overridden win over the preset's defaults, as in a file."""
    if not overrides:
        return spec
    if isinstance(overrides, list):
        overrides = parse_overrides(overrides)
    unknown = sorted(set(overrides) - set(TrainConfig.model_fields))
    if unknown:
        raise OverrideError(
            f"unknown train field(s) {', '.join(unknown)}; fields: {', '.join(TrainConfig.model_fields)}"
        )
    try:
        train = TrainConfig.model_validate({**spec.train.model_dump(exclude_unset=True), **overrides})
    except ValidationError as exc:
        raise OverrideError(_describe(exc.errors(include_url=False))) from None
    spec = spec.with_train(train)
    preset_policy = PRESET_POLICY.get(train.preset, {})
    if "preset" in overrides and preset_policy:  # the preset's policy defaults, as in a file
        policy = PolicySettings.model_validate({**preset_policy, **spec.policy.model_dump(exclude_unset=True)})
        spec = spec.with_policy(policy)
    return spec
