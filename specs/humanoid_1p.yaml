# yaml-language-server: $schema=bsn-spec.schema.json
# One tactic owning every actuator: exactly SAC.
name: humanoid_1p
robot: {env: Humanoid-v5}
tactics:
  - {name: body, actuators: [".*"]}
