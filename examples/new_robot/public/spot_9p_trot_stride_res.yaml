# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Spot (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# Suggested by `bsn suggest` (per=body, roots=attach, structure=tree, task=walk) from spot.xml:
# 12 actuators in 9 tactics. Edit freely; `bsn validate` checks the result.
# walk: actuation position (the model has no actuators): a PD servo per joint, kp 674, kv 13.5, targets = standing pose +- 0.25 rad
# standing pose from the zero pose clipped into range, base 0.675 m above the floor; forward reward 1.48 per m/s by default (1 per standing height)
# (to set it: task: {name: walk, default_pose: {fl_hx: 0, fl_hy: 0, fl_kn: -0.254, fr_hx: 0, fr_hy: 0, fr_kn: -0.256, hl_hx: 0, hl_hy: 0, hl_kn: -0.247, hr_hx: 0, hr_hy: 0, hr_kn: -0.248}})
# The same spec with walk's trot generator and a stride (task.gait: trot, gait_stride: 0.3), as go1_1p_trot_stride.
# As a residual on the generator (action_scale 0.1, no uniform-random warm-up), as go1_1p_trot_stride_res.
name: spot_9p_trot_stride_res
robot: {mjcf: spot.xml, task: {name: walk, gait: trot, gait_stride: 0.3, action_scale: 0.1}}
train: {algorithm: crossq, random_steps: 0}
tactics:
  # hub: fl_hx (body fl_hip), fr_hx (body fr_hip), hl_hx (body hl_hip), hr_hx (body hr_hip)
  - {name: hub, actuators: [fl_hx, fr_hx, hl_hx, hr_hx]}
  # fl_uleg: fl_hy (body fl_uleg)
  # parent hub: body fl_uleg hangs from body fl_hip in the kinematic tree
  - {name: fl_uleg, actuators: [fl_hy], parents: [hub]}
  # fl_lleg: fl_kn (body fl_lleg)
  # parent fl_uleg: body fl_lleg hangs from body fl_uleg in the kinematic tree
  - {name: fl_lleg, actuators: [fl_kn], parents: [fl_uleg]}
  # fr_uleg: fr_hy (body fr_uleg)
  # parent hub: body fr_uleg hangs from body fr_hip in the kinematic tree
  - {name: fr_uleg, actuators: [fr_hy], parents: [hub]}
  # fr_lleg: fr_kn (body fr_lleg)
  # parent fr_uleg: body fr_lleg hangs from body fr_uleg in the kinematic tree
  - {name: fr_lleg, actuators: [fr_kn], parents: [fr_uleg]}
  # hl_uleg: hl_hy (body hl_uleg)
  # parent hub: body hl_uleg hangs from body hl_hip in the kinematic tree
  - {name: hl_uleg, actuators: [hl_hy], parents: [hub]}
  # hl_lleg: hl_kn (body hl_lleg)
  # parent hl_uleg: body hl_lleg hangs from body hl_uleg in the kinematic tree
  - {name: hl_lleg, actuators: [hl_kn], parents: [hl_uleg]}
  # hr_uleg: hr_hy (body hr_uleg)
  # parent hub: body hr_uleg hangs from body hr_hip in the kinematic tree
  - {name: hr_uleg, actuators: [hr_hy], parents: [hub]}
  # hr_lleg: hr_kn (body hr_lleg)
  # parent hr_uleg: body hr_lleg hangs from body hr_uleg in the kinematic tree
  - {name: hr_lleg, actuators: [hr_kn], parents: [hr_uleg]}
