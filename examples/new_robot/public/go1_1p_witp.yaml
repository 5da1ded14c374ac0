# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p with the joint-target interface of "A Walk in the Park" (Smith, Kostrikov, Levine 2022; A1, 12 kg,
# taught to walk in 20 minutes with SAC): 33 Hz control, kp 60 and kd 10 (six times walk's damping ratio:
# smooth, slow targets), +-0.4 rad of reach, and the episode ends past a 30 degree tilt. walk's reward.
name: go1_1p_witp
robot:
  mjcf: go1.xml
  task: {name: walk, control_dt: 0.03, action_scale: 0.4, stiffness: 60, damping: 10, min_upright: 0.866}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
