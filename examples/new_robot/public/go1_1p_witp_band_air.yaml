# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p_witp_band with feet air time as well (air_time_weight 2 per second of swing beyond 0.1 s, up to
# 0.5 s): the band moved Go1 forward furthest, air time made go1_1p lift its feet; together?
name: go1_1p_witp_band_air
robot:
  mjcf: go1.xml
  task:
    name: walk
    control_dt: 0.03
    action_scale: 0.4
    stiffness: 60
    damping: 10
    min_upright: 0.866
    target_speed: 0.5
    healthy_reward: 0
    ctrl_cost_weight: 0
    air_time_weight: 2
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
