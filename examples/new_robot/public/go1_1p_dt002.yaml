# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p at a 50 Hz control step (control_dt 0.02, as legged_gym) instead of Ant's 20 Hz: episodes of
# 1,000 steps are 20 s, not 50 s.
name: go1_1p_dt002
robot: {mjcf: go1.xml, task: {name: walk, control_dt: 0.02}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
