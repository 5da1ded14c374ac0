# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Spot (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# One tactic owning every joint (plain CrossQ), walk's default forward weight (1 per standing height,
# 1.5 for Spot): the reference for spot_9p.
name: spot_1p
robot: {mjcf: spot.xml, task: walk}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
