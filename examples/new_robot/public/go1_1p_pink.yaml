# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p exploring with pink noise (train.exploration_noise_beta 1, Eberhard et al. 2023) instead of white:
# go1_1p stands from its first evaluation on; white noise on stiff joint servos at 20 Hz only jitters the
# legs, where a step needs the same push for several steps in a row.
name: go1_1p_pink
robot: {mjcf: go1.xml, task: walk}
train: {algorithm: crossq, exploration_noise_beta: 1}
tactics:
  - {name: body, actuators: [".*"]}
