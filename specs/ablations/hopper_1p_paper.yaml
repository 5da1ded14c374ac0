# yaml-language-server: $schema=../bsn-spec.schema.json
# SAC-1P with the authors' recipe: the reference for hopper_3p_paper (for one tactic mean = sum,
# so its temperature is 1, three times BSAC-3P's effective 1/3).
name: hopper_1p_paper
robot: {env: Hopper-v5}
train: {preset: paper}
tactics:
  - {name: all, actuators: [thigh_joint, leg_joint, foot_joint]}
