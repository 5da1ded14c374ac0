# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Spot (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# One tactic owning every joint (plain CrossQ), walk's default forward weight (1 per standing height,
# 1.5 for Spot): the reference for spot_9p.
# The same spec with walk's trot generator and a stride (task.gait: trot, gait_stride: 0.3), as go1_1p_trot_stride.
name: spot_1p_trot_stride
robot: {mjcf: spot.xml, task: {name: walk, gait: trot, gait_stride: 0.3}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
