<?xml version="1.0"?>
<!-- ftrobot:design_q 0.0 -1.5582473215725035 -3.0934775596275075 2.5835736130867817 -1.6615396874449284 0.9628749914637399 2.9595608327522167 -->
<robot name="recommended_5267143">
  <material name="joint"><color rgba="0.85 0.45 0.10 1"/></material>
  <material name="link"><color rgba="0.25 0.45 0.75 1"/></material>
  <material name="base"><color rgba="0.30 0.30 0.30 1"/></material>
  <material name="tool"><color rgba="0.10 0.70 0.30 1"/></material>
  <link name="base_link">
    <visual>
      <origin xyz="0.0 0.0 -0.3676806595569058" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.44121679146828696" length="0.7353613191138116"/></geometry>
      <material name="base"/>
    </visual>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_1">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.22060839573414348" length="0.8579215389661136"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.7861984338229309 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="1.5723968676458617"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="1.5723968676458617 0.0 0.0" rpy="-1.4884372193018305 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_2">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.22060839573414348" length="0.8579215389661136"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 1.2028410858348086" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="2.4056821716696173"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.050523142282310377 0.0 2.4056821716696173" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="0.10104628456462075"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.10104628456462075 0.0 2.4056821716696173" rpy="2.0763137086240584 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_3">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.22060839573414348" length="0.8579215389661136"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 1.0780940906793164" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="2.1561881813586328"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.6354978646515655 0.0 2.1561881813586328" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="1.270995729303131"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="1.270995729303131 0.0 2.1561881813586328" rpy="-1.630936199962039 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_4">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.22060839573414348" length="0.8579215389661136"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 1.031720860118477" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="2.063441720236954"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.7688336393218811 0.0 2.063441720236954" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="1.5376672786437622"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="1.5376672786437622 0.0 2.063441720236954" rpy="0.9380499272400562 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_5">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.22060839573414348" length="0.8579215389661136"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.1834592431919697" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="0.3669184863839394"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.6888719567023008 0.0 0.3669184863839394" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="1.3777439134046017"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="1.3777439134046017 0.0 0.3669184863839394" rpy="-1.2343878274993292 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_6">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.22060839573414348" length="0.8579215389661136"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -0.49175430051594965" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="0.9835086010318993"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.7103292716501733 0.0 -0.9835086010318993" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="1.4206585433003467"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="1.4206585433003467 0.0 -0.9835086010318993" rpy="-1.155759724507582 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_7">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.22060839573414348" length="0.8579215389661136"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.44995613246468374" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="0.8999122649293675"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.5011353684247694 0.0 0.8999122649293675" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09804817588184156" length="1.0022707368495387"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link_7"/>
    <child link="tool"/>
    <origin xyz="1.0022707368495387 0.0 0.8999122649293675" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.14707226382276234"/></geometry>
      <material name="tool"/>
    </visual>
  </link>
</robot>
