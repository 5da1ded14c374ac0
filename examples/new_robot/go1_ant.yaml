# yaml-language-server: $schema=../../specs/bsn-spec.schema.json
# Suggested by `bsn suggest` (per=body, roots=attach, structure=tree) from third_party/playground-0.2.0-py3-none-any/mujoco_playground/_src/locomotion/go1/xmls/scene_mjx_feetonly_flat_terrain.xml:
# Ant-v5's reward and termination with the Go1 body; kwargs as in Gymnasium's 'load quadruped' tutorial.
# 12 actuators in 9 tactics. Edit freely; `bsn validate` checks the result.
name: go1_ant_9p
robot: {env: Ant-v5, kwargs: {forward_reward_weight: 1, ctrl_cost_weight: 0.05, contact_cost_weight: 5.0e-4, healthy_reward: 1, main_body: 1, healthy_z_range: [0.195, 0.75], include_cfrc_ext_in_observation: true, exclude_current_positions_from_observation: false, reset_noise_scale: 0.1, frame_skip: 25, max_episode_steps: 1000, xml_file: ../../third_party/playground-0.2.0-py3-none-any/mujoco_playground/_src/locomotion/go1/xmls/scene_mjx_feetonly_flat_terrain.xml}}
tactics:
  # hub: FR_hip (body FR_hip), FL_hip (body FL_hip), RR_hip (body RR_hip), RL_hip (body RL_hip)
  - {name: hub, actuators: [FR_hip, FL_hip, RR_hip, RL_hip]}
  # FR_thigh: FR_thigh (body FR_thigh)
  # parent hub: body FR_thigh hangs from body FR_hip in the kinematic tree
  - {name: FR_thigh, actuators: [FR_thigh], parents: [hub]}
  # FR_calf: FR_calf (body FR_calf)
  # parent FR_thigh: body FR_calf hangs from body FR_thigh in the kinematic tree
  - {name: FR_calf, actuators: [FR_calf], parents: [FR_thigh]}
  # FL_thigh: FL_thigh (body FL_thigh)
  # parent hub: body FL_thigh hangs from body FL_hip in the kinematic tree
  - {name: FL_thigh, actuators: [FL_thigh], parents: [hub]}
  # FL_calf: FL_calf (body FL_calf)
  # parent FL_thigh: body FL_calf hangs from body FL_thigh in the kinematic tree
  - {name: FL_calf, actuators: [FL_calf], parents: [FL_thigh]}
  # RR_thigh: RR_thigh (body RR_thigh)
  # parent hub: body RR_thigh hangs from body RR_hip in the kinematic tree
  - {name: RR_thigh, actuators: [RR_thigh], parents: [hub]}
  # RR_calf: RR_calf (body RR_calf)
  # parent RR_thigh: body RR_calf hangs from body RR_thigh in the kinematic tree
  - {name: RR_calf, actuators: [RR_calf], parents: [RR_thigh]}
  # RL_thigh: RL_thigh (body RL_thigh)
  # parent hub: body RL_thigh hangs from body RL_hip in the kinematic tree
  - {name: RL_thigh, actuators: [RL_thigh], parents: [hub]}
  # RL_calf: RL_calf (body RL_calf)
  # parent RL_thigh: body RL_calf hangs from body RL_thigh in the kinematic tree
  - {name: RL_calf, actuators: [RL_calf], parents: [RL_thigh]}
