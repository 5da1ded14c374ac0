# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# One tactic owning every joint (plain CrossQ), walk's default forward weight (1 per standing height,
# 2.7 for Go1): the reference for go1_9p.
name: go1_1p
robot: {mjcf: go1.xml, task: walk}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
