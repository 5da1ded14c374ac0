# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p_trot_stride as residual RL on a walking generator: the policy's actions move the set points by
# at most 0.1 rad (not 0.25) and it acts from the first step (no uniform-random warm-up, whose +-0.25 rad
# draws break the generator's gait), so that training starts near what the generator alone does
# (8.5-9.2 m in 50 s at zero action).
name: go1_1p_trot_stride_res
robot:
  mjcf: go1.xml
  task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}
train: {algorithm: crossq, random_steps: 0}
tactics:
  - {name: body, actuators: [".*"]}
