# yaml-language-server: $schema=../bsn-spec.schema.json
# hopper_3p with the authors' recipe (train.preset: paper): V network, reward scale 2, fixed
# temperature 1 with entropy: mean (an effective temperature of 1/3 per tactic), clamped-std heads.
name: hopper_3p_paper
robot: {env: Hopper-v5}
train: {preset: paper}
tactics:
  - {name: hip, actuators: [thigh_joint]}
  - {name: knee, actuators: [leg_joint], parents: [hip]}
  - {name: ankle, actuators: [foot_joint], parents: [knee]}
