# yaml-language-server: $schema=../../specs/bsn-spec.schema.json
# quadruped_trot.yaml's robot and task (what `bsn suggest quadruped.urdf --task walk` writes: residual RL on
# walk's trot generator) with one tactic owning every joint (plain CrossQ): the reference its 5-tactic BSN
# is measured against.
name: quadruped_trot_1p
robot: {urdf: quadruped.urdf, task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}}
train: {random_steps: 0}
tactics:
  - {name: body, actuators: [".*"]}
