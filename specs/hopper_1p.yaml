# yaml-language-server: $schema=bsn-spec.schema.json
# One tactic owning every actuator: exactly SAC.
name: hopper_1p
robot: {env: Hopper-v5}
tactics:
  - {name: body, actuators: [thigh_joint, leg_joint, foot_joint]}
