# yaml-language-server: $schema=bsn-spec.schema.json
# The paper's Walker2d BSN: both hips, then each knee, then each ankle.
name: walker2d_5p
robot: {env: Walker2d-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
tactics:
  - {name: hips, actuators: [thigh_joint, thigh_left_joint]}
  - {name: right_knee, actuators: [leg_joint], parents: [hips]}
  - {name: left_knee, actuators: [leg_left_joint], parents: [hips]}
  - {name: right_ankle, actuators: [foot_joint], parents: [right_knee]}
  - {name: left_ankle, actuators: [foot_left_joint], parents: [left_knee]}
