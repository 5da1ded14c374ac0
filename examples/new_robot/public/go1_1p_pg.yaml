# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p with MuJoCo Playground's Go1 control settings (go1/joystick.py: ctrl_dt 0.02, action_scale 0.5):
# the two probes go1_1p_dt002 and go1_1p_as05 at once (Playground trains Go1 with both). Playground's gains (Kp 35, Kd 0.5)
# are not taken: walk's own (kp ~90, kv ~1.8 for Go1) stand it; 35 x 0.5 and 90 x 0.25 give similar torque per action.
name: go1_1p_pg
robot: {mjcf: go1.xml, task: {name: walk, control_dt: 0.02, action_scale: 0.5}}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
