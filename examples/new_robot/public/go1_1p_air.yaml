# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p with legged_gym's feet air time (air_time_weight 5 per second of swing beyond 0.1 s, counted up to
# 0.5 s): standing still pays no air time, a trot with 0.3 s swings about 0.3 per step (the healthy
# reward pays 1). Does a reward for lifting the feet get Go1 past standing?
name: go1_1p_air
robot: {mjcf: go1.xml, task: {name: walk, air_time_weight: 5}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
