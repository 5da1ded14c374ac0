# yaml-language-server: $schema=bsn-spec.schema.json
# One tactic owning every actuator: exactly SAC.
name: hopper_1p
robot: {env: Hopper-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
tactics:
  - {name: body, actuators: [thigh_joint, leg_joint, foot_joint]}
