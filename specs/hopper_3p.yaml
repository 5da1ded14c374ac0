# yaml-language-server: $schema=bsn-spec.schema.json
# The paper's Hopper BSN: a chain hip -> knee -> ankle, one actuator per tactic.
name: hopper_3p
robot: {env: Hopper-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
tactics:
  - {name: hip, actuators: [thigh_joint]}
  - {name: knee, actuators: [leg_joint], parents: [hip]}
  - {name: ankle, actuators: [foot_joint], parents: [knee]}
