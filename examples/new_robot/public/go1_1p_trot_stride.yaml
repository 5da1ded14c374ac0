# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# go1_1p_trot with a stride (task.gait_stride: 0.3, 11 cm): each foot also swings forward in the air and
# back on the floor, so the generator walks by itself; at zero action Go1 goes 8.5-9.2 m in 50 s (return
# about 1,490, 3 seeds). What this probe measures is what the policy adds to that.
name: go1_1p_trot_stride
robot:
  mjcf: go1.xml
  task: {name: walk, gait: trot, gait_stride: 0.3}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
