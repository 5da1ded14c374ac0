<?xml version="1.0"?>
<!-- A small quadruped (primitive geometry) for bsn's examples and tests: a 4 kg box base and
     four 2-joint legs (thigh and calf pitch about y, 20 and 25 N m peak torque) with a sphere
     foot on a fixed joint, 7.4 kg in all. The joint origins are pitched so that the zero pose is
     a slightly bent-knee stance (hips 39 cm above the floor), in which it stands for a few
     seconds without torque. An earlier version (3-joint legs with hip abduction, a deep crouch)
     rolled over or folded under SAC's exploratory actions and had not learnt to stand after
     30k steps; this one learns (examples/new_robot/README.md). -->
<robot name="quadruped">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.25 1"/></material>
  <link name="base">
    <visual><geometry><box size="0.36 0.2 0.08"/></geometry><material name="grey"/></visual>
    <collision><geometry><box size="0.36 0.2 0.08"/></geometry></collision>
    <inertial><mass value="4.0"/><inertia ixx="0.01547" iyy="0.04533" izz="0.05653" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="FR_thigh_joint" type="revolute">
    <parent link="base"/><child link="FR_thigh"/><origin xyz="0.15 -0.12 0" rpy="0 0.4 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="20" velocity="20"/><dynamics damping="2.0" friction="0.1"/>
  </joint>
  <link name="FR_thigh">
    <visual><origin xyz="0 0 -0.1"/><geometry><box size="0.04 0.03 0.2"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><box size="0.04 0.03 0.2"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.6"/><inertia ixx="0.002045" iyy="0.00208" izz="0.000125" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="FR_calf_joint" type="revolute">
    <parent link="FR_thigh"/><child link="FR_calf"/><origin xyz="0 0 -0.2" rpy="0 -0.8 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.0" upper="1.0" effort="25" velocity="20"/><dynamics damping="2.0" friction="0.1"/>
  </joint>
  <link name="FR_calf">
    <visual><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.015" length="0.2"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.015" length="0.2"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/><inertia ixx="0.000678" iyy="0.000678" izz="0.0000225" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="FR_foot_fixed" type="fixed"><parent link="FR_calf"/><child link="FR_foot"/><origin xyz="0 0 -0.2"/></joint>
  <link name="FR_foot">
    <collision><geometry><sphere radius="0.025"/></geometry></collision>
    <visual><geometry><sphere radius="0.025"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.05"/><inertia ixx="0.0000125" iyy="0.0000125" izz="0.0000125" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="FL_thigh_joint" type="revolute">
    <parent link="base"/><child link="FL_thigh"/><origin xyz="0.15 0.12 0" rpy="0 0.4 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="20" velocity="20"/><dynamics damping="2.0" friction="0.1"/>
  </joint>
  <link name="FL_thigh">
    <visual><origin xyz="0 0 -0.1"/><geometry><box size="0.04 0.03 0.2"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><box size="0.04 0.03 0.2"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.6"/><inertia ixx="0.002045" iyy="0.00208" izz="0.000125" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="FL_calf_joint" type="revolute">
    <parent link="FL_thigh"/><child link="FL_calf"/><origin xyz="0 0 -0.2" rpy="0 -0.8 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.0" upper="1.0" effort="25" velocity="20"/><dynamics damping="2.0" friction="0.1"/>
  </joint>
  <link name="FL_calf">
    <visual><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.015" length="0.2"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.015" length="0.2"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/><inertia ixx="0.000678" iyy="0.000678" izz="0.0000225" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="FL_foot_fixed" type="fixed"><parent link="FL_calf"/><child link="FL_foot"/><origin xyz="0 0 -0.2"/></joint>
  <link name="FL_foot">
    <collision><geometry><sphere radius="0.025"/></geometry></collision>
    <visual><geometry><sphere radius="0.025"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.05"/><inertia ixx="0.0000125" iyy="0.0000125" izz="0.0000125" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="RR_thigh_joint" type="revolute">
    <parent link="base"/><child link="RR_thigh"/><origin xyz="-0.15 -0.12 0" rpy="0 0.4 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="20" velocity="20"/><dynamics damping="2.0" friction="0.1"/>
  </joint>
  <link name="RR_thigh">
    <visual><origin xyz="0 0 -0.1"/><geometry><box size="0.04 0.03 0.2"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><box size="0.04 0.03 0.2"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.6"/><inertia ixx="0.002045" iyy="0.00208" izz="0.000125" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="RR_calf_joint" type="revolute">
    <parent link="RR_thigh"/><child link="RR_calf"/><origin xyz="0 0 -0.2" rpy="0 -0.8 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.0" upper="1.0" effort="25" velocity="20"/><dynamics damping="2.0" friction="0.1"/>
  </joint>
  <link name="RR_calf">
    <visual><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.015" length="0.2"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.015" length="0.2"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/><inertia ixx="0.000678" iyy="0.000678" izz="0.0000225" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="RR_foot_fixed" type="fixed"><parent link="RR_calf"/><child link="RR_foot"/><origin xyz="0 0 -0.2"/></joint>
  <link name="RR_foot">
    <collision><geometry><sphere radius="0.025"/></geometry></collision>
    <visual><geometry><sphere radius="0.025"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.05"/><inertia ixx="0.0000125" iyy="0.0000125" izz="0.0000125" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="RL_thigh_joint" type="revolute">
    <parent link="base"/><child link="RL_thigh"/><origin xyz="-0.15 0.12 0" rpy="0 0.4 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="20" velocity="20"/><dynamics damping="2.0" friction="0.1"/>
  </joint>
  <link name="RL_thigh">
    <visual><origin xyz="0 0 -0.1"/><geometry><box size="0.04 0.03 0.2"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><box size="0.04 0.03 0.2"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.6"/><inertia ixx="0.002045" iyy="0.00208" izz="0.000125" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="RL_calf_joint" type="revolute">
    <parent link="RL_thigh"/><child link="RL_calf"/><origin xyz="0 0 -0.2" rpy="0 -0.8 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.0" upper="1.0" effort="25" velocity="20"/><dynamics damping="2.0" friction="0.1"/>
  </joint>
  <link name="RL_calf">
    <visual><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.015" length="0.2"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.015" length="0.2"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/><inertia ixx="0.000678" iyy="0.000678" izz="0.0000225" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="RL_foot_fixed" type="fixed"><parent link="RL_calf"/><child link="RL_foot"/><origin xyz="0 0 -0.2"/></joint>
  <link name="RL_foot">
    <collision><geometry><sphere radius="0.025"/></geometry></collision>
    <visual><geometry><sphere radius="0.025"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.05"/><inertia ixx="0.0000125" iyy="0.0000125" izz="0.0000125" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
</robot>
