"""Step 1, the spec: YAML with positions (`yaml_source`), the pydantic spec language (`models`)
and `--set` overrides (`overrides`). Knows no torch and no robot model."""

from bsn.spec.models import PolicySettings, Spec, TrainConfig, json_schema, load_spec, spec_from_data
from bsn.spec.overrides import OverrideError, apply_overrides

__all__ = [
    "OverrideError",
    "PolicySettings",
    "Spec",
    "TrainConfig",
    "apply_overrides",
    "json_schema",
    "load_spec",
    "spec_from_data",
]
