<?xml version="1.0"?>
<!-- A small 4-joint arm (primitive geometry) for bsn's examples and tests: a yaw joint on the
     base, then shoulder, elbow and wrist pitch, and a tool link on a fixed joint at the tip
     (the reach task's end effector: the last link of the longest chain).
     Efforts are the motors' peak torques (N m). -->
<robot name="arm">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <link name="base_link">
    <visual><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.06" length="0.05"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.06" length="0.05"/></geometry></collision>
    <inertial><origin xyz="0 0 0.025"/><mass value="2.0"/><inertia ixx="0.0022" iyy="0.0022" izz="0.0036" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/><child link="turret"/><origin xyz="0 0 0.05"/>
    <axis xyz="0 0 1"/><limit lower="-3.0" upper="3.0" effort="10" velocity="5"/><dynamics damping="0.5"/>
  </joint>
  <link name="turret">
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.04" length="0.1"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision>
    <inertial><origin xyz="0 0 0.05"/><mass value="0.8"/><inertia ixx="0.001" iyy="0.001" izz="0.00064" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/><child link="upper_arm"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-1.7" upper="1.7" effort="10" velocity="5"/><dynamics damping="0.5"/>
  </joint>
  <link name="upper_arm">
    <visual><origin xyz="0 0 0.15"/><geometry><box size="0.04 0.04 0.3"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.04 0.04 0.3"/></geometry></collision>
    <inertial><origin xyz="0 0 0.15"/><mass value="0.8"/><inertia ixx="0.00611" iyy="0.00611" izz="0.000213" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="6" velocity="5"/><dynamics damping="0.3"/>
  </joint>
  <link name="forearm">
    <visual><origin xyz="0 0 0.125"/><geometry><box size="0.035 0.035 0.25"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.125"/><geometry><box size="0.035 0.035 0.25"/></geometry></collision>
    <inertial><origin xyz="0 0 0.125"/><mass value="0.5"/><inertia ixx="0.00265" iyy="0.00265" izz="0.000102" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="forearm"/><child link="hand"/><origin xyz="0 0 0.25"/>
    <axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="2" velocity="5"/><dynamics damping="0.1"/>
  </joint>
  <link name="hand">
    <visual><origin xyz="0 0 0.04"/><geometry><box size="0.03 0.03 0.08"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.04"/><geometry><box size="0.03 0.03 0.08"/></geometry></collision>
    <inertial><origin xyz="0 0 0.04"/><mass value="0.2"/><inertia ixx="0.000122" iyy="0.000122" izz="0.00003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="tool_joint" type="fixed"><parent link="hand"/><child link="tool"/><origin xyz="0 0 0.08"/></joint>
  <link name="tool">
    <visual><geometry><sphere radius="0.015"/></geometry><material name="orange"/></visual>
    <collision><geometry><sphere radius="0.015"/></geometry></collision>
    <inertial><mass value="0.02"/><inertia ixx="0.0000018" iyy="0.0000018" izz="0.0000018" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
</robot>
