# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# One tactic owning every joint (plain CrossQ), paid Ant-v5's 1 per m/s forward: walk's default until
# the default became 1 per standing height (2.7 for Go1). Its rows (label go1_1p_fw1) are from the robot the
# qpos0 defect shifted, withdrawn: results/go1_walk_shifted_evaluations.csv.
name: go1_1p_fw1
robot: {mjcf: go1.xml, task: {name: walk, forward_weight: 1}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
