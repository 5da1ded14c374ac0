# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# dm_control's suite quadruped (107 kg) as a bare description file: run make_bare_models.py first.
# One tactic on the task and warm-up `bsn suggest --task walk` writes for it (the residual trot; the
# generator alone walks 5.0 m in 50 s, and 5.1 m under Gaussian actions of std 0.2: a robust gait).
name: dm_quadruped_1p_trot_stride_res
robot:
  mjcf: dm_quadruped.xml
  task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}
train: {algorithm: crossq, random_steps: 0}
tactics:
  - {name: body, actuators: [".*"]}
