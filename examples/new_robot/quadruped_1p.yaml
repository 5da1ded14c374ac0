# yaml-language-server: $schema=../../specs/bsn-spec.schema.json
# One tactic owning all 8 joints of examples/new_robot/quadruped.urdf: the reference for quadruped_walk.yaml's
# 5-tactic BSN (the study under CrossQ, issue 28). Both train with the default algorithm, crossq.
name: quadruped_1p
robot: {urdf: quadruped.urdf, task: walk}
tactics:
  - {name: body, actuators: [".*"]}
