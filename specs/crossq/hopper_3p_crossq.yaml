# yaml-language-server: $schema=../bsn-spec.schema.json
# hopper_3p under CrossQ: the crossq-3p label of the study under CrossQ (issue 28).
# The paper's Hopper BSN: a chain hip -> knee -> ankle, one actuator per tactic.
name: hopper_3p_crossq
train: {algorithm: crossq}
robot: {env: Hopper-v5}
tactics:
  - {name: hip, actuators: [thigh_joint]}
  - {name: knee, actuators: [leg_joint], parents: [hip]}
  - {name: ankle, actuators: [foot_joint], parents: [knee]}
