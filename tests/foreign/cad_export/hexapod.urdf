<?xml version="1.0"?>
<robot name="Hexapod_Assembly_v3">
  <material name="base_mat"><color rgba="0.4 0.4 0.45 1.0"/></material>
  <material name="body_mat"><color rgba="0.9 0.5 0.1 1.0"/></material>
  <material name="plate_mat"><color rgba="0.2 0.6 0.3 1.0"/></material>
  <link name="world">
  </link>
  <link name="base_link">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/base_link.stl"/></geometry>
      <material name="base_mat"/>
    </visual>
  </link>
  <link name="Cross_1">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Cylinder_1">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.12105461212975399 -0.11682859476870489 0.1501561198435967" rpy="-0.7755521703568694 -0.0 2.338431265434536"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/cylinder.stl"/></geometry>
      <material name="body_mat"/>
    </visual>
  </link>
  <link name="Rod_1">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_1_a">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_1_b">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/top_plate.stl"/></geometry>
      <material name="plate_mat"/>
    </visual>
  </link>
  <link name="Cross_2">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Cylinder_2">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.12612687143988333 0.10314548066801316 0.1558942658296054" rpy="-0.7755521703568695 -0.0 0.8031613881552571"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/cylinder.stl"/></geometry>
      <material name="body_mat"/>
    </visual>
  </link>
  <link name="Rod_2">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_2_a">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_2_b">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_2">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.005303300858899129 -0.005303300858899129 0.0" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/plate_part.stl"/></geometry>
      <material name="plate_mat"/>
    </visual>
  </link>
  <link name="Cross_3">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Cylinder_3">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.1486970915849787 -0.030070787454050896 0.16683801334246867" rpy="-0.7755521703568693 0.0 -1.8503589393518547"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/cylinder.stl"/></geometry>
      <material name="body_mat"/>
    </visual>
  </link>
  <link name="Rod_3">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_3_a">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_3_b">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_3">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.0019411428382689055 -0.007244443697168035 0.0" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/plate_part.stl"/></geometry>
      <material name="plate_mat"/>
    </visual>
  </link>
  <link name="Cross_4">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Cylinder_4">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.03780192700474366 -0.14202272551401346 0.1710279502078512" rpy="-0.7755521703568693 -0.0 2.8975564905484523"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/cylinder.stl"/></geometry>
      <material name="body_mat"/>
    </visual>
  </link>
  <link name="Rod_4">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_4_a">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_4_b">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_4">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.007244443697168035 -0.0019411428382689055 0.0" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/plate_part.stl"/></geometry>
      <material name="plate_mat"/>
    </visual>
  </link>
  <link name="Cross_5">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Cylinder_5">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.023414893044187313 0.1531122381861988 0.16388528091729895" rpy="-0.7755521703568695 -0.0 0.24403616304134074"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/cylinder.stl"/></geometry>
      <material name="body_mat"/>
    </visual>
  </link>
  <link name="Rod_5">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_5_a">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_5_b">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_5">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.007244443697168035 0.0019411428382689055 0.0" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/plate_part.stl"/></geometry>
      <material name="plate_mat"/>
    </visual>
  </link>
  <link name="Cross_6">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Cylinder_6">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.16162493290744684 0.03538884300931988 0.15321556987827636" rpy="-0.7755521703568689 0.0 -1.2912337142379384"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/cylinder.stl"/></geometry>
      <material name="body_mat"/>
    </visual>
  </link>
  <link name="Rod_6">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_6_a">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Ball_6_b">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_6">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.0019411428382689055 0.007244443697168035 0.0" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="package://cad_hexapod/meshes/plate_part.stl"/></geometry>
      <material name="plate_mat"/>
    </visual>
  </link>
  <link name="Top_Plate_closing_2">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_closing_3">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_closing_4">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_closing_5">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="Top_Plate_closing_6">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <joint name="world_to_base" type="fixed">
    <origin xyz="0.0 0.0 -0.015" rpy="0.0 -0.0 0.0"/>
    <parent link="world"/><child link="base_link"/>
  </joint>
  <joint name="Revolute_1" type="revolute">
    <origin xyz="0.6622593705922535 -0.16678223031557762 0.015" rpy="0.0 -0.0 0.0"/>
    <parent link="base_link"/><child link="Cross_1"/>
    <axis xyz="-0.6944353905047181 0.7195550628093446 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_2" type="revolute">
    <origin xyz="0.02159551557915962 -0.0069533382005557975 0.010501656761624062" rpy="0.0 -0.0 0.0"/>
    <parent link="Cross_1"/><child link="Cylinder_1"/>
    <axis xyz="-0.5137871846043522 -0.4958508703754055 -0.7001104507749374"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Slider_1" type="prismatic">
    <origin xyz="-0.0580836097071491 -0.05605591048366387 0.06090179950736296" rpy="0.0 -0.0 0.0"/>
    <parent link="Cylinder_1"/><child link="Rod_1"/>
    <axis xyz="-0.5037680193808386 -0.4861814742803279 0.7140345626898701"/>
    <limit lower="-0.014" upper="0.014" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_3" type="revolute">
    <origin xyz="-0.20771265355797297 -0.20067803551776864 0.28081956968990596" rpy="0.0 -0.0 0.0"/>
    <parent link="Rod_1"/><child link="Ball_1_a"/>
    <axis xyz="-0.6205445805637456 -0.6205445805637457 -0.47942553860420306"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_4" type="revolute">
    <origin xyz="0.0005289382400746057 0.0005289382400746057 0.01437572310848495" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_1_a"/><child link="Ball_1_b"/>
    <axis xyz="0.4541206052450291 0.45412060524502923 -0.7665174177954319"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_5" type="revolute">
    <origin xyz="-0.41858756114636564 0.4299405762774913 -0.009581467722442893" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_1_b"/><child link="Top_Plate"/>
    <axis xyz="0.7071067811865476 -0.7071067811865475 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_6" type="revolute">
    <origin xyz="0.6732901239881269 0.19653919818804225 0.002521128268268927" rpy="0.0 -0.0 0.0"/>
    <parent link="base_link"/><child link="Cross_2"/>
    <axis xyz="-0.1428977207110459 0.7682933308138866 -0.6239435865865536"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_7" type="revolute">
    <origin xyz="0.015637021493415504 -0.009120515571217097 0.017242382507346436" rpy="0.0 -0.0 0.0"/>
    <parent link="Cross_2"/><child link="Cylinder_2"/>
    <axis xyz="-0.8519378052796431 -0.41635673633737563 -0.31756738504102416"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Slider_2" type="prismatic">
    <origin xyz="-0.06315586901727843 0.042372796382972144 0.06663994549337166" rpy="0.0 -0.0 0.0"/>
    <parent link="Cylinder_2"/><child link="Rod_2"/>
    <axis xyz="-0.5037680193808386 0.4861814742803279 0.7140345626898701"/>
    <limit lower="-0.014" upper="0.014" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_8" type="revolute">
    <origin xyz="-0.20100702020252154 0.1939724021623172 0.2756388752099075" rpy="0.0 -0.0 0.0"/>
    <parent link="Rod_2"/><child link="Ball_2_a"/>
    <axis xyz="0.050018754981393077 -0.05001875498139309 -0.9974949866040544"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_9" type="revolute">
    <origin xyz="0.008267910149124313 -0.008267910149124313 0.008396683258731774" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_2_a"/><child link="Ball_2_b"/>
    <axis xyz="-0.7014478159150638 0.7014478159150638 0.12626132858470082"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_10" type="revolute">
    <origin xyz="-0.0034647968400391416 0.0140713985578374 0.0015782666073087537" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_2_b"/><child link="Top_Plate_2"/>
    <axis xyz="0.7071067811865476 0.7071067811865475 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_11" type="revolute">
    <origin xyz="-0.16682793475928875 0.6842752264251778 0.0036792643654390157" rpy="0.0 -0.0 0.0"/>
    <parent link="base_link"/><child link="Cross_3"/>
    <axis xyz="0.7172698406237905 0.4063574011415012 -0.5660367817280492"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_12" type="revolute">
    <origin xyz="-0.011633347012479867 -0.02152302275178719 0.005140498897313068" rpy="0.0 -0.0 0.0"/>
    <parent link="Cross_3"/><child link="Cylinder_3"/>
    <axis xyz="-0.18080331999972976 0.893058315263811 0.4120157824831944"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Slider_3" type="prismatic">
    <origin xyz="0.06458090192665945 -0.005922641796824113 0.07758369300623494" rpy="0.0 -0.0 0.0"/>
    <parent link="Cylinder_3"/><child link="Rod_3"/>
    <axis xyz="0.672929517266554 -0.1931851652578136 0.7140345626898701"/>
    <limit lower="-0.014" upper="0.014" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_13" type="revolute">
    <origin xyz="0.2614333538183878 -0.07520055384746704 0.27962910363490845" rpy="0.0 -0.0 0.0"/>
    <parent link="Rod_3"/><child link="Ball_3_a"/>
    <axis xyz="-0.7738453088233836 0.20735122556583838 -0.5984721441039565"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_14" type="revolute">
    <origin xyz="0.012927080987816808 -0.0034638009111772616 -0.005302228455810576" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_3_a"/><child link="Ball_3_b"/>
    <axis xyz="-0.4150902319666373 0.11122309244150783 0.9029559917480093"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_15" type="revolute">
    <origin xyz="-0.0032474850613140593 0.008634732352686858 0.01128694989685014" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_3_b"/><child link="Top_Plate_3"/>
    <axis xyz="0.25881904510252074 0.9659258262890683 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_16" type="revolute">
    <origin xyz="-0.4752660147034067 0.49238879773749383 0.017208788180688703" rpy="0.0 -0.0 0.0"/>
    <parent link="base_link"/><child link="Cross_4"/>
    <axis xyz="0.9854366063588258 -0.12929745465447293 0.11043940903443521"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_17" type="revolute">
    <origin xyz="-0.01996814214671877 -0.008248819288978915 -0.012578961783319104" rpy="0.0 -0.0 0.0"/>
    <parent link="Cross_4"/><child link="Cylinder_4"/>
    <axis xyz="0.017294001302817386 0.7223178921378921 0.6913449068420268"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Slider_4" type="prismatic">
    <origin xyz="-0.016656739769029316 -0.057101895571745775 0.08177362987161742" rpy="0.0 -0.0 0.0"/>
    <parent link="Cylinder_4"/><child link="Rod_4"/>
    <axis xyz="-0.16916149788571547 -0.6793666395381415 0.7140345626898702"/>
    <limit lower="-0.013999999999999945" upper="0.014000000000000056" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_18" type="revolute">
    <origin xyz="-0.07008832741013082 -0.2807921328098094 0.28912165735284423" rpy="0.0 -0.0 0.0"/>
    <parent link="Rod_4"/><child link="Ball_4_a"/>
    <axis xyz="-0.24237282558447404 -0.904547699455286 0.35078322768961984"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_19" type="revolute">
    <origin xyz="0.0007167340879676853 0.0026748880318121504 -0.014126295780560016" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_4_a"/><child link="Ball_4_b"/>
    <axis xyz="0.13655953343016006 0.5096471170192574 0.849477080293104"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_20" type="revolute">
    <origin xyz="-0.0055374495292910275 0.008311731801009609 0.0106184635036638" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_4_b"/><child link="Top_Plate_4"/>
    <axis xyz="-0.9659258262890682 0.258819045102521 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_21" type="revolute">
    <origin xyz="-0.4976557635383167 -0.5096467957454568 0.028324531138183087" rpy="0.0 -0.0 0.0"/>
    <parent link="base_link"/><child link="Cross_5"/>
    <axis xyz="-0.13405083538666795 -0.7336024457436806 0.6662265569091543"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_22" type="revolute">
    <origin xyz="-0.011965427272365325 0.014417304624756655 -0.016552035450261283" rpy="0.0 -0.0 0.0"/>
    <parent link="Cross_5"/><child link="Cylinder_5"/>
    <axis xyz="0.9764295986732466 0.01698295267446409 0.21516695413854642"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Slider_5" type="prismatic">
    <origin xyz="-0.002269705808472855 0.0681914082439311 0.07463096058106522" rpy="0.0 -0.0 0.0"/>
    <parent link="Cylinder_5"/><child link="Rod_5"/>
    <axis xyz="-0.16916149788571533 0.6793666395381415 0.7140345626898701"/>
    <limit lower="-0.014" upper="0.014" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_23" type="revolute">
    <origin xyz="-0.06711901947908316 0.26971052474782214 0.295389126252599" rpy="0.0 -0.0 0.0"/>
    <parent link="Rod_5"/><child link="Ball_5_a"/>
    <axis xyz="0.0545579675202969 -0.20361310674344063 0.9775301176650971"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_24" type="revolute">
    <origin xyz="0.0026892947503307507 -0.010036584644762397 -0.009962711911413347" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_5_a"/><child link="Ball_5_b"/>
    <axis xyz="-0.2587899540426933 0.9658172569757459 0.014992858780988532"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_25" type="revolute">
    <origin xyz="-0.010479318122701753 0.010131572873927908 0.00018741073476236103" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_5_b"/><child link="Top_Plate_5"/>
    <axis xyz="-0.9659258262890683 -0.2588190451025208 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_26" type="revolute">
    <origin xyz="-0.18694682243142413 -0.6925514234856012 0.024879123107499658" rpy="0.0 -0.0 0.0"/>
    <parent link="base_link"/><child link="Cross_6"/>
    <axis xyz="-0.2886745429829855 -0.8201672541626678 0.493956155374983"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_27" type="revolute">
    <origin xyz="-0.004442300662812648 0.02448116425694158 -0.0024369163805552565" rpy="0.0 -0.0 0.0"/>
    <parent link="Cross_6"/><child link="Cylinder_6"/>
    <axis xyz="0.6810527681648226 -0.5385212782458842 -0.49614711512962695"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Slider_6" type="prismatic">
    <origin xyz="0.07750874324912768 0.011240697352093099 0.06396124954204262" rpy="0.0 -0.0 0.0"/>
    <parent link="Cylinder_6"/><child link="Rod_6"/>
    <axis xyz="0.6729295172665536 0.19318516525781368 0.7140345626898704"/>
    <limit lower="-0.013999999999999778" upper="0.014000000000000222" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_28" type="revolute">
    <origin xyz="0.2623265825336375 0.07543989376037463 0.29266922833165193" rpy="0.0 -0.0 0.0"/>
    <parent link="Rod_6"/><child link="Ball_6_a"/>
    <axis xyz="-0.6845224372983729 -0.1834172342750825 0.7055403255703919"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_29" type="revolute">
    <origin xyz="0.013520467685023962 0.003622798397493243 0.003360543343686795" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_6_a"/><child link="Ball_6_b"/>
    <axis xyz="-0.5340194649632174 -0.14309008437939402 -0.8332757279512569"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Revolute_30" type="revolute">
    <origin xyz="-0.004734100473771319 -0.009033069751910427 -0.010415946599390713" rpy="0.0 -0.0 0.0"/>
    <parent link="Ball_6_b"/><child link="Top_Plate_6"/>
    <axis xyz="0.2588190451025203 -0.9659258262890684 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="1"/>
  </joint>
  <joint name="Top_Plate_weld_2" type="fixed">
    <origin xyz="0.42956736957082764 0.4295673695708276 0.0" rpy="0.0 -0.0 0.0"/>
    <parent link="Top_Plate"/><child link="Top_Plate_closing_2"/>
  </joint>
  <joint name="Top_Plate_weld_3" type="fixed">
    <origin xyz="0.15723256989978135 0.586799939470609 0.0" rpy="0.0 -0.0 0.0"/>
    <parent link="Top_Plate"/><child link="Top_Plate_closing_3"/>
  </joint>
  <joint name="Top_Plate_weld_4" type="fixed">
    <origin xyz="-0.5867999394706089 0.15723256989978152 0.0" rpy="0.0 -0.0 0.0"/>
    <parent link="Top_Plate"/><child link="Top_Plate_closing_4"/>
  </joint>
  <joint name="Top_Plate_weld_5" type="fixed">
    <origin xyz="-0.586799939470609 -0.15723256989978138 0.0" rpy="0.0 -0.0 0.0"/>
    <parent link="Top_Plate"/><child link="Top_Plate_closing_5"/>
  </joint>
  <joint name="Top_Plate_weld_6" type="fixed">
    <origin xyz="0.15723256989978107 -0.586799939470609 0.0" rpy="0.0 -0.0 0.0"/>
    <parent link="Top_Plate"/><child link="Top_Plate_closing_6"/>
  </joint>
</robot>
