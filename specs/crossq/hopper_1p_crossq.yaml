# yaml-language-server: $schema=../bsn-spec.schema.json
# One tactic owning every actuator, trained with CrossQ: the `crossq` label of the study.
name: hopper_1p_crossq
robot: {env: Hopper-v5}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [thigh_joint, leg_joint, foot_joint]}
