# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# Suggested by `bsn suggest` (per=body, roots=attach, structure=tree, task=walk) from go1.xml:
# 12 actuators in 9 tactics. Edit freely; `bsn validate` checks the result.
# walk: actuation position (the model has no actuators): a PD servo per joint, kp 95.4, kv 1.91, targets = standing pose +- 0.25 rad
# standing pose from the zero pose clipped into range, moved 25% of the way to the middle of each joint's range, base 0.373 m above the floor; forward reward 2.68 per m/s by default (1 per standing height)
# (to set it: task: {name: walk, default_pose: {FR_hip_joint: 0, FR_thigh_joint: 0.477, FR_calf_joint: -1.13, FL_hip_joint: 0, FL_thigh_joint: 0.477, FL_calf_joint: -1.13, RR_hip_joint: 0, RR_thigh_joint: 0.477, RR_calf_joint: -1.13, RL_hip_joint: 0, RL_thigh_joint: 0.477, RL_calf_joint: -1.13}})
# go1_9p with go1_1p_trot_stride_res's task and warm-up: the suggested 9-tactic BSN against that one-tactic probe.
name: go1_9p_trot_stride_res
robot: {mjcf: go1.xml, task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}}
train: {algorithm: crossq, random_steps: 0}
tactics:
  # hub: FR_hip_joint (body FR_hip), FL_hip_joint (body FL_hip), RR_hip_joint (body RR_hip), RL_hip_joint (body RL_hip)
  - {name: hub, actuators: [FR_hip_joint, FL_hip_joint, RR_hip_joint, RL_hip_joint]}
  # FR_thigh: FR_thigh_joint (body FR_thigh)
  # parent hub: body FR_thigh hangs from body FR_hip in the kinematic tree
  - {name: FR_thigh, actuators: [FR_thigh_joint], parents: [hub]}
  # FR_calf: FR_calf_joint (body FR_calf)
  # parent FR_thigh: body FR_calf hangs from body FR_thigh in the kinematic tree
  - {name: FR_calf, actuators: [FR_calf_joint], parents: [FR_thigh]}
  # FL_thigh: FL_thigh_joint (body FL_thigh)
  # parent hub: body FL_thigh hangs from body FL_hip in the kinematic tree
  - {name: FL_thigh, actuators: [FL_thigh_joint], parents: [hub]}
  # FL_calf: FL_calf_joint (body FL_calf)
  # parent FL_thigh: body FL_calf hangs from body FL_thigh in the kinematic tree
  - {name: FL_calf, actuators: [FL_calf_joint], parents: [FL_thigh]}
  # RR_thigh: RR_thigh_joint (body RR_thigh)
  # parent hub: body RR_thigh hangs from body RR_hip in the kinematic tree
  - {name: RR_thigh, actuators: [RR_thigh_joint], parents: [hub]}
  # RR_calf: RR_calf_joint (body RR_calf)
  # parent RR_thigh: body RR_calf hangs from body RR_thigh in the kinematic tree
  - {name: RR_calf, actuators: [RR_calf_joint], parents: [RR_thigh]}
  # RL_thigh: RL_thigh_joint (body RL_thigh)
  # parent hub: body RL_thigh hangs from body RL_hip in the kinematic tree
  - {name: RL_thigh, actuators: [RL_thigh_joint], parents: [hub]}
  # RL_calf: RL_calf_joint (body RL_calf)
  # parent RL_thigh: body RL_calf hangs from body RL_thigh in the kinematic tree
  - {name: RL_calf, actuators: [RL_calf_joint], parents: [RL_thigh]}
