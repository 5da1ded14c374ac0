# yaml-language-server: $schema=../../specs/bsn-spec.schema.json
# quadruped_1p with walk's trot generator and a stride (task.gait: trot, gait_stride: 0.3): what the
# generator alone does on the fixture (public/zero_action.py), and a spec to train on it.
name: quadruped_1p_trot_stride
robot: {urdf: quadruped.urdf, task: {name: walk, gait: trot, gait_stride: 0.3}}
tactics:
  - {name: body, actuators: [".*"]}
