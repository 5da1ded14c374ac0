# yaml-language-server: $schema=bsn-spec.schema.json
# Humanoid 3P as the thesis groups it: the abdomen is the parent of a legs tactic and an
# arms tactic. (The authors' released code scatters this structure's outputs into the
# wrong action indices; bsn maps each tactic to its actuators by name.)
name: humanoid_3p
robot: {env: Humanoid-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
tactics:
  - {name: abdomen, actuators: ["abdomen_.*"]}
  - {name: legs, actuators: ["right_hip_.*", right_knee, "left_hip_.*", left_knee], parents: [abdomen]}
  - {name: arms, actuators: ["right_shoulder.*", right_elbow, "left_shoulder.*", left_elbow], parents: [abdomen]}
