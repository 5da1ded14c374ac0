# yaml-language-server: $schema=../bsn-spec.schema.json
# One tactic owning every actuator, trained with CrossQ: the `crossq` label of the study.
name: humanoid_1p_crossq
robot: {env: Humanoid-v5}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
