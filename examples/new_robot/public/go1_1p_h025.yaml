# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p paying a quarter of the healthy reward (0.25 per step, not 1): standing still pays 250 per episode,
# walking at 0.3 m/s adds 0.8 per step, and a fall costs a quarter of what it did. Is standing still
# (go1_1p at 100k) a local optimum that the healthy reward's weight makes?
name: go1_1p_h025
robot: {mjcf: go1.xml, task: {name: walk, healthy_reward: 0.25}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
