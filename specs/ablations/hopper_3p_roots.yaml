# yaml-language-server: $schema=../bsn-spec.schema.json
# Ablation of hopper_3p: the same three groups with no edges (three independent sub-policies).
# Against hopper_3p it separates the cost of conditioning on parents from that of separate networks.
name: hopper_3p_roots
robot: {env: Hopper-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
tactics:
  - {name: hip, actuators: [thigh_joint]}
  - {name: knee, actuators: [leg_joint]}
  - {name: ankle, actuators: [foot_joint]}
