# yaml-language-server: $schema=../../specs/bsn-spec.schema.json
# Suggested by `bsn suggest` (per=body, roots=attach, structure=tree, task=walk) from examples/new_robot/quadruped.urdf:
# 8 actuators in 5 tactics. Edit freely; `bsn validate` checks the result.
# walk: actuation position (the model has no actuators): a PD servo per joint, kp 57.1, kv 1.14, targets = standing pose +- 0.1 rad
# standing pose from the zero pose clipped into range, base 0.392 m above the floor; forward reward 2.55 per m/s by default (1 per standing height)
# (to set it: task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1, default_pose: {FR_thigh_joint: 0, FR_calf_joint: 0, FL_thigh_joint: 0, FL_calf_joint: 0, RR_thigh_joint: 0, RR_calf_joint: 0, RL_thigh_joint: 0, RL_calf_joint: 0}})
# gait: trot, the policy as a residual on it: the generator alone (zero action) stays up and walks at least 3.6 m in 20 s (3 episodes); actions add at most 0.1 rad to its set points, and random_steps: 0 (uniform-random warm-up actions break its gait). For plain PD targets instead: task: walk and no train line (bsn then finds its own standing pose, and targets +- 0.25 rad)
name: quadruped_trot_5p
robot: {urdf: quadruped.urdf, task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}}
train: {random_steps: 0}
tactics:
  # hub: FR_thigh_joint (body FR_thigh), FL_thigh_joint (body FL_thigh), RR_thigh_joint (body RR_thigh), RL_thigh_joint (body RL_thigh)
  - {name: hub, actuators: [FR_thigh_joint, FL_thigh_joint, RR_thigh_joint, RL_thigh_joint]}
  # FR_calf: FR_calf_joint (body FR_calf)
  # parent hub: body FR_calf hangs from body FR_thigh in the kinematic tree
  - {name: FR_calf, actuators: [FR_calf_joint], parents: [hub]}
  # FL_calf: FL_calf_joint (body FL_calf)
  # parent hub: body FL_calf hangs from body FL_thigh in the kinematic tree
  - {name: FL_calf, actuators: [FL_calf_joint], parents: [hub]}
  # RR_calf: RR_calf_joint (body RR_calf)
  # parent hub: body RR_calf hangs from body RR_thigh in the kinematic tree
  - {name: RR_calf, actuators: [RR_calf_joint], parents: [hub]}
  # RL_calf: RL_calf_joint (body RL_calf)
  # parent hub: body RL_calf hangs from body RL_thigh in the kinematic tree
  - {name: RL_calf, actuators: [RL_calf_joint], parents: [hub]}
