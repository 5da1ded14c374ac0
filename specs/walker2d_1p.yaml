# yaml-language-server: $schema=bsn-spec.schema.json
# One tactic owning every actuator: exactly SAC.
name: walker2d_1p
robot: {env: Walker2d-v5}
tactics:
  - {name: body, actuators: ["0..5"]}
