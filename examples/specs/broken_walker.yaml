# A deliberately broken spec: `bsn validate examples/specs/broken_walker.yaml` lists every problem.
name: broken_walker
robot: {env: Walker2d-v5}
tactics:
  - {name: hips, actuators: [thigh_joint, thigh_left_jiont]}
  - {name: right_knee, actuators: [leg_joint], parents: [hips]}
  - {name: left_knee, actuators: [leg_left_joint, 7], parents: [hip]}
  - {name: right_ankle, actuators: [foot_joint, leg_joint], parents: [right_knee, left_ankle]}
  - {name: left_ankle, actuators: [foot_left_joint], parents: [right_ankle]}
