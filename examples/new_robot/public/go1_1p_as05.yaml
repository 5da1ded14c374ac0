# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p with twice the action scale (targets = standing pose +- 0.5 rad): does more reach per action
# let the policy find a gait sooner than +- 0.25 rad?
name: go1_1p_as05
robot: {mjcf: go1.xml, task: {name: walk, action_scale: 0.5}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
