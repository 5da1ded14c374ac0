# yaml-language-server: $schema=../bsn-spec.schema.json
# hopper_1p_crossq with 512-wide critics: the `crossq-w512` row of the README's critic-width table.
name: hopper_1p_crossq_w512
robot: {env: Hopper-v5}
train: {algorithm: crossq, critic_hidden: [512, 512]}
tactics:
  - {name: body, actuators: [thigh_joint, leg_joint, foot_joint]}
