# yaml-language-server: $schema=../bsn-spec.schema.json
# Ablation of hopper_3p: one shared observation encoder with small per-tactic heads.
name: hopper_3p_shared
robot: {env: Hopper-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
policy: {trunk: shared}
tactics:
  - {name: hip, actuators: [thigh_joint]}
  - {name: knee, actuators: [leg_joint], parents: [hip]}
  - {name: ankle, actuators: [foot_joint], parents: [knee]}
