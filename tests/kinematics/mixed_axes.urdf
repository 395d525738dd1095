<?xml version="1.0"?>
<!-- A 7-joint test arm for the kinematics kernels: its axes are x, y, z, a general axis,
     -y (an unaligned axis to Pinocchio), another general axis and x again; four joints turn
     a full turn, three have limits. Not a design: only its kinematics are checked. -->
<robot name="mixed_axes">
  <link name="base_link"/>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_1"/>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.1 0.05 0.4" rpy="0.3 -0.2 0.5"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="100" velocity="1"/>
  </joint>
  <link name="link_2"/>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.35 0 0.05" rpy="-0.7 0.1 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_3"/>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 -0.1 0.45" rpy="0.2 0.9 -0.4"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="100" velocity="1"/>
  </joint>
  <link name="link_4"/>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.3 0.02 0" rpy="1.1 0 -0.3"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_5"/>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0.25 0.1" rpy="-0.5 0.4 1.2"/>
    <axis xyz="-0.48 0.6 0.64"/>
    <limit lower="-1.8" upper="1.9" effort="100" velocity="1"/>
  </joint>
  <link name="link_6"/>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0.12 0 0.08" rpy="0 -0.6 0.3"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_7"/>
  <joint name="tool_joint" type="fixed">
    <parent link="link_7"/>
    <child link="tool"/>
    <origin xyz="0.05 0.1 0.2" rpy="0.3 0.2 -0.1"/>
  </joint>
  <link name="tool"/>
</robot>
