# yaml-language-server: $schema=../bsn-spec.schema.json
# hopper_1p_crossq with 1024-wide critics: the `crossq-w1024` row of the README's critic-width table.
name: hopper_1p_crossq_w1024
robot: {env: Hopper-v5}
train: {algorithm: crossq, critic_hidden: [1024, 1024]}
tactics:
  - {name: body, actuators: [thigh_joint, leg_joint, foot_joint]}
