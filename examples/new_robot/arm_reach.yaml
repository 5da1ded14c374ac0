# yaml-language-server: $schema=../../specs/bsn-spec.schema.json
# Suggested by `bsn suggest` (per=body, roots=attach, structure=tree, task=reach) from examples/new_robot/arm.urdf:
# 4 actuators in 4 tactics. Edit freely; `bsn validate` checks the result.
name: arm_4p
robot: {urdf: arm.urdf, task: reach}
tactics:
  # turret: base_yaw (body turret)
  - {name: turret, actuators: [base_yaw]}
  # upper_arm: shoulder (body upper_arm)
  # parent turret: body upper_arm hangs from body turret in the kinematic tree
  - {name: upper_arm, actuators: [shoulder], parents: [turret]}
  # forearm: elbow (body forearm)
  # parent upper_arm: body forearm hangs from body upper_arm in the kinematic tree
  - {name: forearm, actuators: [elbow], parents: [upper_arm]}
  # hand: wrist (body hand)
  # parent forearm: body hand hangs from body forearm in the kinematic tree
  - {name: hand, actuators: [wrist], parents: [forearm]}
