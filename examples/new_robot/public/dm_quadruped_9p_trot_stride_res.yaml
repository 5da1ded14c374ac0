# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# dm_control's suite quadruped (107 kg) as a bare description file: run make_bare_models.py first.
# Suggested by `bsn suggest` (per=body, roots=attach, structure=tree, task=walk) from dm_quadruped.xml:
# 16 actuators in 9 tactics. Edit freely; `bsn validate` checks the result.
# walk: actuation position (the model has no actuators): a PD servo per joint, kp 1.09e+03, kv 21.9, targets = standing pose + gait +- 0.1 rad
# standing pose from the zero pose clipped into range, base 0.491 m above the floor; forward reward 2.04 per m/s by default (1 per standing height)
# (to set it: task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1, default_pose: {yaw_front_left: 0, pitch_front_left: 0, knee_front_left: 0, ankle_front_left: 0, yaw_front_right: 0, pitch_front_right: 0, knee_front_right: 0, ankle_front_right: 0, yaw_back_right: 0, pitch_back_right: 0, knee_back_right: 0, ankle_back_right: 0, yaw_back_left: 0, pitch_back_left: 0, knee_back_left: 0, ankle_back_left: 0}})
# gait: trot, the policy as a residual on it: the generator alone (zero action) stays up and walks at least 1.9 m in 20 s (3 episodes); actions add at most 0.1 rad to its set points, and random_steps: 0 (uniform-random warm-up actions break its gait). For plain PD targets instead: task: walk and no train line (bsn then finds its own standing pose, and targets +- 0.25 rad)
# As suggested, with train.algorithm: crossq (as the Go1 and Spot specs): the 9-tactic BSN against dm_quadruped_1p_trot_stride_res.
name: dm_quadruped_9p_trot_stride_res
robot: {mjcf: dm_quadruped.xml, task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}}
train: {algorithm: crossq, random_steps: 0}
tactics:
  # hub: yaw_front_left (body hip_front_left), pitch_front_left (body hip_front_left), yaw_front_right (body hip_front_right), pitch_front_right (body hip_front_right), yaw_back_right (body hip_back_right), pitch_back_right (body hip_back_right), yaw_back_left (body hip_back_left), pitch_back_left (body hip_back_left)
  - {name: hub, actuators: [yaw_front_left, pitch_front_left, yaw_front_right, pitch_front_right, yaw_back_right, pitch_back_right, yaw_back_left, pitch_back_left]}
  # knee_front_left: knee_front_left (body knee_front_left)
  # parent hub: body knee_front_left hangs from body hip_front_left in the kinematic tree
  - {name: knee_front_left, actuators: [knee_front_left], parents: [hub]}
  # ankle_front_left: ankle_front_left (body ankle_front_left)
  # parent knee_front_left: body ankle_front_left hangs from body knee_front_left in the kinematic tree
  - {name: ankle_front_left, actuators: [ankle_front_left], parents: [knee_front_left]}
  # knee_front_right: knee_front_right (body knee_front_right)
  # parent hub: body knee_front_right hangs from body hip_front_right in the kinematic tree
  - {name: knee_front_right, actuators: [knee_front_right], parents: [hub]}
  # ankle_front_right: ankle_front_right (body ankle_front_right)
  # parent knee_front_right: body ankle_front_right hangs from body knee_front_right in the kinematic tree
  - {name: ankle_front_right, actuators: [ankle_front_right], parents: [knee_front_right]}
  # knee_back_right: knee_back_right (body knee_back_right)
  # parent hub: body knee_back_right hangs from body hip_back_right in the kinematic tree
  - {name: knee_back_right, actuators: [knee_back_right], parents: [hub]}
  # ankle_back_right: ankle_back_right (body ankle_back_right)
  # parent knee_back_right: body ankle_back_right hangs from body knee_back_right in the kinematic tree
  - {name: ankle_back_right, actuators: [ankle_back_right], parents: [knee_back_right]}
  # knee_back_left: knee_back_left (body knee_back_left)
  # parent hub: body knee_back_left hangs from body hip_back_left in the kinematic tree
  - {name: knee_back_left, actuators: [knee_back_left], parents: [hub]}
  # ankle_back_left: ankle_back_left (body ankle_back_left)
  # parent knee_back_left: body ankle_back_left hangs from body knee_back_left in the kinematic tree
  - {name: ankle_back_left, actuators: [ankle_back_left], parents: [knee_back_left]}
