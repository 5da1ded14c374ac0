"""Step 1, the spec: YAML with positions (`yaml_source`), the pydantic spec language (`models`)
and `--set` overrides (`overrides`). Knows no torch and no robot model."""

from bsn.spec.models import PolicySettings, Spec, TrainConfig, json_schema, load_spec, spec_from_data

__all__ = ["PolicySettings", "Spec", "TrainConfig", "json_schema", "load_spec", "spec_from_data"]
