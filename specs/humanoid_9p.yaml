# yaml-language-server: $schema=bsn-spec.schema.json
# The authors' Humanoid 9P BSN: abdomen -> hip -> knee and abdomen -> shoulder -> elbow per side.
name: humanoid_9p
robot: {env: Humanoid-v5}
train: {algorithm: sac}  # as docs/results.md's study ran it; the default, crossq, is in specs/crossq/
tactics:
  - {name: abdomen, actuators: ["abdomen_.*"]}
  - {name: right_hip, actuators: ["right_hip_.*"], parents: [abdomen]}
  - {name: right_knee, actuators: [right_knee], parents: [right_hip]}
  - {name: left_hip, actuators: ["left_hip_.*"], parents: [abdomen]}
  - {name: left_knee, actuators: [left_knee], parents: [left_hip]}
  - {name: right_shoulder, actuators: ["right_shoulder.*"], parents: [abdomen]}
  - {name: right_elbow, actuators: [right_elbow], parents: [right_shoulder]}
  - {name: left_shoulder, actuators: ["left_shoulder.*"], parents: [abdomen]}
  - {name: left_elbow, actuators: [left_elbow], parents: [left_shoulder]}
