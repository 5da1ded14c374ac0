# yaml-language-server: $schema=bsn-spec.schema.json
# One tactic owning every actuator: exactly SAC.
name: humanoid_1p
robot: {env: Humanoid-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
tactics:
  - {name: body, actuators: [".*"]}
