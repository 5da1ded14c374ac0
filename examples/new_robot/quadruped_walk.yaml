# yaml-language-server: $schema=../../specs/bsn-spec.schema.json
# Suggested by `bsn suggest` (per=body, roots=attach, structure=tree, task=walk) from examples/new_robot/quadruped.urdf:
# 8 actuators in 5 tactics. Edit freely; `bsn validate` checks the result.
name: quadruped_5p
robot: {urdf: quadruped.urdf, task: walk}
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
