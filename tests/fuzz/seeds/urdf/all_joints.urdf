<?xml version="1.0"?>
<robot name="chain">
  <link name="pelvis"><inertial><mass value="10"/><origin xyz="0 0 0.1" rpy="0 0 0"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="femur_r"><inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="tibia_r"/>
  <link name="patella_r"/>
  <link name="foot_r"/>
  <link name="slider"/>
  <joint name="hip_flexion_r" type="revolute">
    <parent link="pelvis"/><child link="femur_r"/>
    <origin xyz="-0.05 -0.08 -0.07" rpy="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="2.0" effort="1" velocity="1"/>
  </joint>
  <joint name="knee_angle_r" type="continuous">
    <parent link="femur_r"/><child link="tibia_r"/>
    <origin xyz="0 -0.4 0"/><axis xyz="0 0 -1"/>
  </joint>
  <joint name="patella_r_joint" type="revolute">
    <parent link="femur_r"/><child link="patella_r"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="hip_flexion_r" multiplier="0.5" offset="0.1"/>
  </joint>
  <joint name="ankle_r" type="fixed">
    <parent link="tibia_r"/><child link="foot_r"/><origin xyz="0 -0.43 0"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="pelvis"/><child link="slider"/><axis xyz="1 0 0"/>
    <limit lower="-0.1" upper="0.1" effort="1" velocity="1"/>
  </joint>
</robot>
