# yaml-language-server: $schema=../bsn-spec.schema.json
# One tactic owning every actuator, trained with CrossQ: the `crossq` label of the study.
name: walker2d_1p_crossq
robot: {env: Walker2d-v5}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: ["0..5"]}
