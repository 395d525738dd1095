<?xml version="1.0"?>
<!-- ftrobot:design_q 0.0 2.161403411673264 1.0545171926061156 2.7249754289276193 -1.4926514635574277 1.6318030245083222 1.1183824564767957 -->
<robot name="recommended_4312657">
  <material name="joint"><color rgba="0.85 0.45 0.10 1"/></material>
  <material name="link"><color rgba="0.25 0.45 0.75 1"/></material>
  <material name="base"><color rgba="0.30 0.30 0.30 1"/></material>
  <material name="tool"><color rgba="0.10 0.70 0.30 1"/></material>
  <link name="base_link">
    <visual>
      <origin xyz="0.0 0.0 -0.348316848872174" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.4179802186466088" length="0.696633697744348"/></geometry>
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
      <geometry><cylinder radius="0.2089901093233044" length="0.8127393140350726"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.7103292716501733 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="1.4206585433003467"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="1.4206585433003467 0.0 0.0" rpy="-1.155759724507582 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_2">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2089901093233044" length="0.8127393140350726"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 1.1175529451334347" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="2.2351058902668695"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.43026549501693734 0.0 2.2351058902668695" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="0.8605309900338747"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.8605309900338747 0.0 2.2351058902668695" rpy="-1.9393539662823776 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_3">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2089901093233044" length="0.8127393140350726"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 1.023144161084152" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="2.046288322168304"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.08644431937589077 0.0 2.046288322168304" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="0.17288863875178154"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.17288863875178154 0.0 2.046288322168304" rpy="-1.7213797735172993 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_4">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2089901093233044" length="0.8127393140350726"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 1.1868705467669267" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="2.3737410935338534"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.050523142282310404 0.0 2.3737410935338534" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="0.10104628456462081"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.10104628456462081 0.0 2.3737410935338534" rpy="2.0763137086240584 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_5">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2089901093233044" length="0.8127393140350726"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 1.2670415231434962" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="2.5340830462869923"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.6649358286966005 0.0 2.5340830462869923" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="1.329871657393201"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="1.329871657393201 0.0 2.5340830462869923" rpy="-1.5996965892026112 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_6">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2089901093233044" length="0.8127393140350726"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -0.6484053963981898" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="1.2968107927963797"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.24854197229899647 0.0 -1.2968107927963797" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="0.49708394459799293"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0.49708394459799293 0.0 -1.2968107927963797" rpy="1.5990217648933012 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_7">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2089901093233044" length="0.8127393140350726"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -0.19032335566999695" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="0.3806467113399939"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.5030151828336212 0.0 -0.3806467113399939" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.09288449303257973" length="1.0060303656672425"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link_7"/>
    <child link="tool"/>
    <origin xyz="1.0060303656672425 0.0 -0.3806467113399939" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1393267395488696"/></geometry>
      <material name="tool"/>
    </visual>
  </link>
</robot>
