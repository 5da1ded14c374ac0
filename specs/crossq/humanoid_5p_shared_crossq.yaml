# yaml-language-server: $schema=../bsn-spec.schema.json
# ablations/humanoid_5p_shared under CrossQ: the crossq-5p-shared label of the study under CrossQ (issue 28).
# humanoid_5p with one shared observation encoder and small per-tactic heads (the affordable Humanoid BSN).
# The paper's Humanoid 5P BSN: the abdomen is the parent of the four limbs.
name: humanoid_5p_shared_crossq
train: {algorithm: crossq}
robot: {env: Humanoid-v5}
policy: {trunk: shared}
tactics:
  - {name: abdomen, actuators: ["abdomen_.*"]}
  - {name: right_leg, actuators: ["right_hip_.*", right_knee], parents: [abdomen]}
  - {name: left_leg, actuators: ["left_hip_.*", left_knee], parents: [abdomen]}
  - {name: right_arm, actuators: ["right_shoulder.*", right_elbow], parents: [abdomen]}
  - {name: left_arm, actuators: ["left_shoulder.*", left_elbow], parents: [abdomen]}
