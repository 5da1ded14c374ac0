# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# One tactic owning every joint (plain CrossQ), paid 3 per m/s forward: about 1 per standing height
# (0.37 m) per second, so that walking pays as much as standing does.
name: go1_1p_fw3
robot: {mjcf: go1.xml, task: {name: walk, forward_weight: 3}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
