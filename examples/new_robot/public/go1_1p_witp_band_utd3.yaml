# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p_witp_band with three gradient updates per environment step (A Walk in the Park trains with 20;
# CrossQ is made for 1): does a higher update-to-data ratio turn the band's shuffle into a gait by 100k?
# go1_1p_witp with A Walk in the Park's reward as well: a forward-speed band (full pay for 0.5-1 m/s,
# half for standing still, none at -0.5 or 2 m/s), no healthy reward, no control cost. Standing pays
# 500 an episode here, walking in the band 1,000; the episode still ends past a 30 degree tilt.
name: go1_1p_witp_band_utd3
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
train: {algorithm: crossq, utd_ratio: 3}
tactics:
  - {name: body, actuators: [".*"]}
