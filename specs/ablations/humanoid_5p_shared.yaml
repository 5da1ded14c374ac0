# yaml-language-server: $schema=../bsn-spec.schema.json
# humanoid_5p with one shared observation encoder and small per-tactic heads (the affordable Humanoid BSN).
# The paper's Humanoid 5P BSN: the abdomen is the parent of the four limbs.
name: humanoid_5p_shared
robot: {env: Humanoid-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
policy: {trunk: shared}
tactics:
  - {name: abdomen, actuators: ["abdomen_.*"]}
  - {name: right_leg, actuators: ["right_hip_.*", right_knee], parents: [abdomen]}
  - {name: left_leg, actuators: ["left_hip_.*", left_knee], parents: [abdomen]}
  - {name: right_arm, actuators: ["right_shoulder.*", right_elbow], parents: [abdomen]}
  - {name: left_arm, actuators: ["left_shoulder.*", left_elbow], parents: [abdomen]}
