<?xml version="1.0"?>
<!-- ftrobot:design_q 0.0 -3.087928334918368 -1.1961440657899847 2.6607076810323815 1.6615396874449284 -2.5835736130867817 -1.958668662848703 -->
<robot name="recommended_3254176">
  <material name="joint"><color rgba="0.85 0.45 0.10 1"/></material>
  <material name="link"><color rgba="0.25 0.45 0.75 1"/></material>
  <material name="base"><color rgba="0.30 0.30 0.30 1"/></material>
  <material name="tool"><color rgba="0.10 0.70 0.30 1"/></material>
  <link name="base_link">
    <visual>
      <origin xyz="0.0 0.0 -0.39298859332516867" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.4715863119902024" length="0.7859771866503373"/></geometry>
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
      <geometry><cylinder radius="0.2357931559951012" length="0.9169733844253934"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.7074619477318128 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="1.4149238954636256"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="1.4149238954636256 0.0 0.0" rpy="-1.9836677682374895 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_2">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2357931559951012" length="0.9169733844253934"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -0.8496690330471086" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="1.6993380660942172"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.7861984338229309 0.0 -1.6993380660942172" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="1.5723968676458617"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="1.5723968676458617 0.0 -1.6993380660942172" rpy="-1.4884372193018305 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_3">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2357931559951012" length="0.9169733844253934"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -1.096502642987033" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="2.193005285974066"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.2784148970531798 0.0 -2.193005285974066" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="0.5568297941063596"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.5568297941063596 0.0 -2.193005285974066" rpy="0.8643873619153745 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_4">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2357931559951012" length="0.9169733844253934"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 1.3785504635795487" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="2.7571009271590974"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.6888719567023007 0.0 2.7571009271590974" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="1.3777439134046015"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="1.3777439134046015 0.0 2.7571009271590974" rpy="-1.2343878274993292 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_5">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2357931559951012" length="0.9169733844253934"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -0.18345924319196977" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="0.36691848638393953"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.7688336393218812 0.0 -0.36691848638393953" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="1.5376672786437624"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="1.5376672786437624 0.0 -0.36691848638393953" rpy="0.9380499272400562 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_6">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2357931559951012" length="0.9169733844253934"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -1.0317208601184769" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="2.0634417202369537"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.6354978646515654 0.0 -2.0634417202369537" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="1.2709957293031309"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="1.2709957293031309 0.0 -2.0634417202369537" rpy="-1.630936199962039 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="link_7">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.2357931559951012" length="0.9169733844253934"/></geometry>
      <material name="joint"/>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -0.262085049704854" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="0.524170099409708"/></geometry>
      <material name="link"/>
    </visual>
    <visual>
      <origin xyz="0.5024678123412728 0.0 -0.524170099409708" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.10479695822004498" length="1.0049356246825456"/></geometry>
      <material name="link"/>
    </visual>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link_7"/>
    <child link="tool"/>
    <origin xyz="1.0049356246825456 0.0 -0.524170099409708" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.15719543733006747"/></geometry>
      <material name="tool"/>
    </visual>
  </link>
</robot>
