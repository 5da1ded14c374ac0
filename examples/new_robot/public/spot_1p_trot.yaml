# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Spot (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# One tactic owning every joint (plain CrossQ), walk's default forward weight (1 per standing height,
# 1.5 for Spot): the reference for spot_9p.
# The same spec with walk's trot generator (task.gait: trot), as go1_1p_trot: the probe matrix of issue 27.
name: spot_1p_trot
robot: {mjcf: spot.xml, task: {name: walk, gait: trot}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
