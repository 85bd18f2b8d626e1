<?xml version="1.0"?>
<robot name="gough">
  <material name="base_grey"><color rgba="0.45 0.45 0.5 1.0"/></material>
  <material name="platform_blue"><color rgba="0.2 0.4 0.85 1.0"/></material>
  <material name="leg_orange"><color rgba="0.95 0.45 0.05 1.0"/></material>
  <material name="piston_silver"><color rgba="0.8 0.8 0.82 1.0"/></material>
  <link name="base">
    <visual name="base_disc">
      <origin xyz="0 0 -0.010285523812109376" rpy="0 0 0"/>
      <geometry><cylinder radius="0.5479991111231771" length="0.02057104762421875"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>
  <joint name="platform_joint" type="floating">
    <parent link="base"/><child link="platform"/>
  </joint>
  <link name="platform">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="platform_disc">
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.3411420952484375" length="0.015085434924427083"/></geometry>
      <material name="platform_blue"/>
    </visual>
  </link>
  <joint name="platform_anchor_1_joint" type="fixed">
    <origin xyz="0.1928362829059618 -0.2298133329356934 0.0" rpy="0 0 0"/>
    <parent link="platform"/><child link="platform_anchor_1"/>
  </joint>
  <link name="platform_anchor_1"/>
  <joint name="platform_anchor_2_joint" type="fixed">
    <origin xyz="0.1928362829059618 0.2298133329356934 0.0" rpy="0 0 0"/>
    <parent link="platform"/><child link="platform_anchor_2"/>
  </joint>
  <link name="platform_anchor_2"/>
  <joint name="platform_anchor_3_joint" type="fixed">
    <origin xyz="0.10260604299770064 0.2819077862357725 0.0" rpy="0 0 0"/>
    <parent link="platform"/><child link="platform_anchor_3"/>
  </joint>
  <link name="platform_anchor_3"/>
  <joint name="platform_anchor_4_joint" type="fixed">
    <origin xyz="-0.2954423259036624 0.05209445330007908 0.0" rpy="0 0 0"/>
    <parent link="platform"/><child link="platform_anchor_4"/>
  </joint>
  <link name="platform_anchor_4"/>
  <joint name="platform_anchor_5_joint" type="fixed">
    <origin xyz="-0.2954423259036624 -0.05209445330007914 0.0" rpy="0 0 0"/>
    <parent link="platform"/><child link="platform_anchor_5"/>
  </joint>
  <link name="platform_anchor_5"/>
  <joint name="platform_anchor_6_joint" type="fixed">
    <origin xyz="0.1026060429977007 -0.2819077862357725 0.0" rpy="0 0 0"/>
    <parent link="platform"/><child link="platform_anchor_6"/>
  </joint>
  <link name="platform_anchor_6"/>
  <joint name="leg1_u1" type="revolute">
    <origin xyz="0.492403876506104 -0.08682408883346517 0.0" rpy="0.2100715143864268 -0.4630709009500788 -0.0"/>
    <parent link="base"/><child link="leg1_cardan"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg1_cardan">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="leg1_u2" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg1_cardan"/><child link="leg1_cylinder"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg1_cylinder">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg1_cylinder_visual">
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.42"/></geometry>
      <material name="leg_orange"/>
    </visual>
  </link>
  <joint name="leg1_prismatic" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg1_cylinder"/><child link="leg1_piston"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.18" effort="0" velocity="0"/>
  </joint>
  <link name="leg1_piston">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg1_piston_visual">
      <origin xyz="0 0 0.4097144761878906" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.3805710476242188"/></geometry>
      <material name="piston_silver"/>
    </visual>
  </link>
  <joint name="leg1_tip_joint" type="fixed">
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <parent link="leg1_piston"/><child link="leg1_tip"/>
  </joint>
  <link name="leg1_tip"/>
  <joint name="leg2_u1" type="revolute">
    <origin xyz="0.492403876506104 0.08682408883346517 0.0" rpy="-0.2100715143864268 -0.4630709009500788 -0.0"/>
    <parent link="base"/><child link="leg2_cardan"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg2_cardan">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="leg2_u2" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg2_cardan"/><child link="leg2_cylinder"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg2_cylinder">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg2_cylinder_visual">
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.42"/></geometry>
      <material name="leg_orange"/>
    </visual>
  </link>
  <joint name="leg2_prismatic" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg2_cylinder"/><child link="leg2_piston"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.18" effort="0" velocity="0"/>
  </joint>
  <link name="leg2_piston">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg2_piston_visual">
      <origin xyz="0 0 0.4097144761878906" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.3805710476242188"/></geometry>
      <material name="piston_silver"/>
    </visual>
  </link>
  <joint name="leg2_tip_joint" type="fixed">
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <parent link="leg2_piston"/><child link="leg2_tip"/>
  </joint>
  <link name="leg2_tip"/>
  <joint name="leg3_u1" type="revolute">
    <origin xyz="-0.17101007166283436 0.4698463103929542 0.0" rpy="0.2776351125179677 0.4278545460248564 0.0"/>
    <parent link="base"/><child link="leg3_cardan"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg3_cardan">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="leg3_u2" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg3_cardan"/><child link="leg3_cylinder"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg3_cylinder">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg3_cylinder_visual">
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.42"/></geometry>
      <material name="leg_orange"/>
    </visual>
  </link>
  <joint name="leg3_prismatic" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg3_cylinder"/><child link="leg3_piston"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.18" effort="0" velocity="0"/>
  </joint>
  <link name="leg3_piston">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg3_piston_visual">
      <origin xyz="0 0 0.4097144761878906" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.3805710476242188"/></geometry>
      <material name="piston_silver"/>
    </visual>
  </link>
  <joint name="leg3_tip_joint" type="fixed">
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <parent link="leg3_piston"/><child link="leg3_tip"/>
  </joint>
  <link name="leg3_tip"/>
  <joint name="leg4_u1" type="revolute">
    <origin xyz="-0.3213938048432697 0.383022221559489 0.0" rpy="0.5036344927106489 0.04322552324690687 0.0"/>
    <parent link="base"/><child link="leg4_cardan"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg4_cardan">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="leg4_u2" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg4_cardan"/><child link="leg4_cylinder"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg4_cylinder">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg4_cylinder_visual">
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.42"/></geometry>
      <material name="leg_orange"/>
    </visual>
  </link>
  <joint name="leg4_prismatic" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg4_cylinder"/><child link="leg4_piston"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.18" effort="0" velocity="0"/>
  </joint>
  <link name="leg4_piston">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg4_piston_visual">
      <origin xyz="0 0 0.4097144761878906" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.3805710476242188"/></geometry>
      <material name="piston_silver"/>
    </visual>
  </link>
  <joint name="leg4_tip_joint" type="fixed">
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <parent link="leg4_piston"/><child link="leg4_tip"/>
  </joint>
  <link name="leg4_tip"/>
  <joint name="leg5_u1" type="revolute">
    <origin xyz="-0.32139380484326974 -0.38302222155948895 0.0" rpy="-0.5036344927106488 0.043225523246906976 0.0"/>
    <parent link="base"/><child link="leg5_cardan"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg5_cardan">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="leg5_u2" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg5_cardan"/><child link="leg5_cylinder"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg5_cylinder">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg5_cylinder_visual">
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.42"/></geometry>
      <material name="leg_orange"/>
    </visual>
  </link>
  <joint name="leg5_prismatic" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg5_cylinder"/><child link="leg5_piston"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.18" effort="0" velocity="0"/>
  </joint>
  <link name="leg5_piston">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg5_piston_visual">
      <origin xyz="0 0 0.4097144761878906" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.3805710476242188"/></geometry>
      <material name="piston_silver"/>
    </visual>
  </link>
  <joint name="leg5_tip_joint" type="fixed">
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <parent link="leg5_piston"/><child link="leg5_tip"/>
  </joint>
  <link name="leg5_tip"/>
  <joint name="leg6_u1" type="revolute">
    <origin xyz="-0.17101007166283427 -0.4698463103929542 0.0" rpy="-0.2776351125179677 0.4278545460248564 0.0"/>
    <parent link="base"/><child link="leg6_cardan"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg6_cardan">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="leg6_u2" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg6_cardan"/><child link="leg6_cylinder"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
  </joint>
  <link name="leg6_cylinder">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg6_cylinder_visual">
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.42"/></geometry>
      <material name="leg_orange"/>
    </visual>
  </link>
  <joint name="leg6_prismatic" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="leg6_cylinder"/><child link="leg6_piston"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.18" effort="0" velocity="0"/>
  </joint>
  <link name="leg6_piston">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual name="leg6_piston_visual">
      <origin xyz="0 0 0.4097144761878906" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.3805710476242188"/></geometry>
      <material name="piston_silver"/>
    </visual>
  </link>
  <joint name="leg6_tip_joint" type="fixed">
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <parent link="leg6_piston"/><child link="leg6_tip"/>
  </joint>
  <link name="leg6_tip"/>
</robot>
