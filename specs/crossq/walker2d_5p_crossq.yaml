# yaml-language-server: $schema=../bsn-spec.schema.json
# walker2d_5p under CrossQ: the crossq-5p label of the study under CrossQ (issue 28).
# The paper's Walker2d BSN: both hips, then each knee, then each ankle.
name: walker2d_5p_crossq
train: {algorithm: crossq}
robot: {env: Walker2d-v5}
tactics:
  - {name: hips, actuators: [thigh_joint, thigh_left_joint]}
  - {name: right_knee, actuators: [leg_joint], parents: [hips]}
  - {name: left_knee, actuators: [leg_left_joint], parents: [hips]}
  - {name: right_ankle, actuators: [foot_joint], parents: [right_knee]}
  - {name: left_ankle, actuators: [foot_left_joint], parents: [left_knee]}
