# yaml-language-server: $schema=../bsn-spec.schema.json
# SAC-1P with the authors' recipe at BSAC-3P's effective temperature (alpha 1/3): if it matches
# hopper_3p_paper, the paper's gain came from the temperature, not from the structure.
name: hopper_1p_paper_alpha3
robot: {env: Hopper-v5}
train: {preset: paper, alpha: 0.3333333333333333}
tactics:
  - {name: all, actuators: [thigh_joint, leg_joint, foot_joint]}
