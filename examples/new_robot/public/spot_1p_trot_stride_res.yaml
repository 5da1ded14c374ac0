# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Spot (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# One tactic owning every joint (plain CrossQ), walk's default forward weight (1 per standing height,
# 1.5 for Spot): the reference for spot_9p.
# The same spec with walk's trot generator and a stride (task.gait: trot, gait_stride: 0.3), as go1_1p_trot_stride.
# As a residual on the generator (action_scale 0.1, no uniform-random warm-up), as go1_1p_trot_stride_res.
name: spot_1p_trot_stride_res
robot: {mjcf: spot.xml, task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}}
train: {algorithm: crossq, random_steps: 0}
tactics:
  - {name: body, actuators: [".*"]}
