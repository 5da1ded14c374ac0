# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p_witp exploring with pink noise (train.exploration_noise_beta 1): do temporally correlated pushes
# find a gait sooner under A Walk in the Park's damped joint targets?
name: go1_1p_witp_pink
robot:
  mjcf: go1.xml
  task: {name: walk, control_dt: 0.03, action_scale: 0.4, stiffness: 60, damping: 10, min_upright: 0.866}
train: {algorithm: crossq, exploration_noise_beta: 1}
tactics:
  - {name: body, actuators: [".*"]}
