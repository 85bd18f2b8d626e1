<?xml version="1.0"?>
<robot name="hexapode_maison">
  <material name="gris"><color rgba="0.5 0.5 0.5 1.0"/></material>
  <material name="orange"><color rgba="0.95 0.45 0.05 1.0"/></material>
  <material name="argent"><color rgba="0.8 0.8 0.82 1.0"/></material>
  <material name="bleu"><color rgba="0.2 0.4 0.85 1.0"/></material>
  <link name="socle">
    <visual>
      <origin xyz="0.0 0.0 -0.02" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="package://hexa_description/meshes/socle.stl"/></geometry>
      <material name="gris"/>
    </visual>
  </link>
  <link name="capot">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="-0.15641368042302065 0.012183567338503471 1.5411844235396788"/>
      <geometry><mesh filename="package://hexa_description/meshes/capot.stl"/></geometry>
      <material name="gris"/>
    </visual>
  </link>
  <link name="pied1_croisillon">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied1_corps">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.11024418047555806 0.12094781886616528 0.1246380592699414" rpy="-0.6571284215806722 0.6993582800196944 1.4344823548815646"/>
      <geometry><mesh filename="meshes/verin.stl"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="pied1_tige">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.0987004819887306 -0.10382714793875175 -0.09415309287334134" rpy="0.8722758101994235 0.547046235901029 1.9696658699911205"/>
      <geometry><mesh filename="meshes/tige.stl"/></geometry>
      <material name="argent"/>
    </visual>
  </link>
  <link name="pied1_rotule_a">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied1_rotule_b">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="plateau">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 1.5707963267948966"/>
      <geometry><mesh filename="meshes/plateau.obj"/></geometry>
      <material name="bleu"/>
    </visual>
  </link>
  <link name="pied2_croisillon">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied2_corps">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.064113412953858 -0.04080906711724591 0.1911567167436597" rpy="0.18798853594674286 -0.3303888226358767 2.0443965460238327"/>
      <geometry><mesh filename="meshes/verin.stl"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="pied2_tige">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.08823037334542846 0.1017723009235853 -0.10603992962825237" rpy="-0.41885792526266064 -0.8269663940292143 1.4006336357598297"/>
      <geometry><mesh filename="meshes/tige.stl"/></geometry>
      <material name="argent"/>
    </visual>
  </link>
  <link name="pied2_rotule">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied3_croisillon">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied3_corps">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.001183505724345335 0.07976531773310905 0.18961248228142624" rpy="-0.09498932449802577 -0.3873361499666812 -1.3385489360355394"/>
      <geometry><mesh filename="meshes/verin.stl"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="pied3_tige">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.030673246732147247 0.08886776519712017 -0.1433469181227751" rpy="-0.548736850675909 0.19983093195270837 3.123188723487928"/>
      <geometry><mesh filename="meshes/tige.stl"/></geometry>
      <material name="argent"/>
    </visual>
  </link>
  <link name="pied3_rotule">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied4_croisillon">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied4_corps">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.01872169309889149 -0.16453872617938575 0.12203813269041597" rpy="-0.9163064323000054 -0.22616414845670105 3.0844936493699104"/>
      <geometry><mesh filename="meshes/verin.stl"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="pied4_tige">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.03144409566669665 0.1672747966333571 0.020422486393480238" rpy="-1.8309791837013885 1.0893174360354674 3.095689635400259"/>
      <geometry><mesh filename="meshes/tige.stl"/></geometry>
      <material name="argent"/>
    </visual>
  </link>
  <link name="pied4_rotule">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied5_croisillon">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied5_corps">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.1734651778259054 0.02824003389818841 0.10690712138601313" rpy="0.8716750701215311 0.6308048411072608 1.27182408145651"/>
      <geometry><mesh filename="meshes/verin.stl"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="pied5_tige">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.058782895051733064 0.022742921531916788 -0.15941768239768517" rpy="-0.24748221772350254 0.2867163365258505 -1.0983253576329144"/>
      <geometry><mesh filename="meshes/tige.stl"/></geometry>
      <material name="argent"/>
    </visual>
  </link>
  <link name="pied5_rotule">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied6_croisillon">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="pied6_corps">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="0.0736757837434861 0.1454111003706528 0.12547625597923523" rpy="-0.7708902196009731 0.554100709341259 0.027455793610089825"/>
      <geometry><mesh filename="meshes/verin.stl"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="pied6_tige">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual>
      <origin xyz="-0.0577172220187368 0.13007391610029795 -0.09558328998466062" rpy="-0.701409369090443 0.7526504320844043 -2.0436110755926644"/>
      <geometry><mesh filename="meshes/tige.stl"/></geometry>
      <material name="argent"/>
    </visual>
  </link>
  <link name="pied6_rotule">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="plateau_rotule_2">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="plateau_rotule_3">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="plateau_rotule_4">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="plateau_rotule_5">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <link name="plateau_rotule_6">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <joint name="socle_capot" type="fixed">
    <origin xyz="0.0 0.0 -0.05" rpy="0.016846750884739987 0.15598384145733588 0.02997371779547004"/>
    <parent link="socle"/><child link="capot"/>
  </joint>
  <joint name="pied1_rot_a" type="revolute">
    <origin xyz="0.492403876506104 -0.08682408883346517 0.0" rpy="-0.884981484907877 0.09973289265528422 0.21377299001462946"/>
    <parent link="socle"/><child link="pied1_croisillon"/>
    <axis xyz="-0.5215687442342153 0.7052276875462437 0.48022906383945735"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied1_rot_b" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="1.5408739419428412 -0.2776712994369579 0.19308851668623367"/>
    <parent link="pied1_croisillon"/><child link="pied1_corps"/>
    <axis xyz="-0.8121984685193945 -0.5549586174782198 -0.17987379081292793"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied1_verin" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="-0.4931498778856233 -1.1474164994740716 0.8106948457733654"/>
    <parent link="pied1_corps"/><child link="pied1_tige"/>
    <axis xyz="0.5757634737427464 0.6056695789271153 0.5492365460035747"/>
    <limit lower="0.6" upper="0.78" effort="100" velocity="1"/>
  </joint>
  <joint name="pied1_rotule_1" type="revolute">
    <origin xyz="-2.220446049250313e-16 0.0 -1.1102230246251565e-16" rpy="-0.5776832265851839 0.15862290902915133 -2.0113147830159015"/>
    <parent link="pied1_tige"/><child link="pied1_rotule_a"/>
    <axis xyz="0.05183257861087429 -0.8856299140206314 0.461490020679057"/>
    <limit lower="-0.8" upper="0.8" effort="100" velocity="1"/>
  </joint>
  <joint name="pied1_rotule_2" type="revolute">
    <origin xyz="0.0 0.0 -5.551115123125783e-17" rpy="-0.3310092108416544 0.4938431660865763 1.761782974506755"/>
    <parent link="pied1_rotule_a"/><child link="pied1_rotule_b"/>
    <axis xyz="-0.3671456376192323 -0.4793762938738836 -0.7971213518962513"/>
    <limit lower="-0.8" upper="0.8" effort="100" velocity="1"/>
  </joint>
  <joint name="pied1_rotule_3" type="revolute">
    <origin xyz="0.024297182271459578 0.25117175532346764 -0.1622417833401606" rpy="-0.6396113307113969 -0.1371116361307103 -0.8478981665074317"/>
    <parent link="pied1_rotule_b"/><child link="plateau"/>
    <axis xyz="0.6427876096865394 -0.766044443118978 0.0"/>
    <limit lower="-0.8" upper="0.8" effort="100" velocity="1"/>
  </joint>
  <joint name="pied2_rot_a" type="revolute">
    <origin xyz="0.492403876506104 0.08682408883346517 0.0" rpy="-1.114355962224892 0.5854404214406026 -1.222949595967683"/>
    <parent link="socle"/><child link="pied2_croisillon"/>
    <axis xyz="-0.39942606517669865 0.5633569935476327 -0.723248032336371"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied2_rot_b" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="1.6486032809791404 -0.5496377513804518 -1.303183336457268"/>
    <parent link="pied2_croisillon"/><child link="pied2_corps"/>
    <axis xyz="0.1892390380470655 -0.9454119551150975 -0.2653013788212763"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied2_verin" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="-0.3226278485714757 0.632641827113931 0.8870345081437473"/>
    <parent link="pied2_corps"/><child link="pied2_tige"/>
    <axis xyz="-0.514686708954304 -0.5936827493633323 0.6185777111521095"/>
    <limit lower="0.6" upper="0.78" effort="100" velocity="1"/>
  </joint>
  <joint name="pied2_bout" type="fixed">
    <origin xyz="8.326672684688674e-17 0.0 -1.1102230246251565e-16" rpy="1.0347438204439865 -0.1960620257926579 0.37403093049519454"/>
    <parent link="pied2_tige"/><child link="pied2_rotule"/>
  </joint>
  <joint name="pied3_rot_a" type="revolute">
    <origin xyz="-0.17101007166283436 0.4698463103929542 0.0" rpy="1.1675755915445012 0.3205867737727345 1.0643642860709133"/>
    <parent link="socle"/><child link="pied3_croisillon"/>
    <axis xyz="0.6153390528918046 -0.48972366497066855 0.6176799996389017"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied3_rot_b" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.81438963017307 -0.5896187767226873 -1.7296030478876923"/>
    <parent link="pied3_croisillon"/><child link="pied3_corps"/>
    <axis xyz="-0.7472737404922775 0.6141786506518351 -0.2537056204623216"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied3_verin" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="-0.4909139446590588 0.5737493262904046 1.7190559966183552"/>
    <parent link="pied3_corps"/><child link="pied3_tige"/>
    <axis xyz="-0.17893058608858572 -0.5184048969435713 0.8362058407993338"/>
    <limit lower="0.6" upper="0.78" effort="100" velocity="1"/>
  </joint>
  <joint name="pied3_bout" type="fixed">
    <origin xyz="5.551115123125783e-17 5.551115123125783e-17 -2.220446049250313e-16" rpy="-1.0655549423028998 0.21618475857528185 -1.5449806758465348"/>
    <parent link="pied3_tige"/><child link="pied3_rotule"/>
  </joint>
  <joint name="pied4_rot_a" type="revolute">
    <origin xyz="-0.3213938048432697 0.383022221559489 0.0" rpy="0.7360272972865793 -0.4778449292714515 0.3313580292059569"/>
    <parent link="socle"/><child link="pied4_croisillon"/>
    <axis xyz="0.8416076592684462 -0.5193547017494763 -0.14821350016580698"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied4_rot_b" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="-1.2223716312215032 0.1421275062652798 -0.27820327835101333"/>
    <parent link="pied4_croisillon"/><child link="pied4_corps"/>
    <axis xyz="0.2526260622797301 0.5947806020591547 0.7631619147148182"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied4_verin" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="-1.468029561077525 0.7282132002851922 -1.1824915011441461"/>
    <parent link="pied4_corps"/><child link="pied4_tige"/>
    <axis xyz="0.1834272881445871 -0.9757877169255332 -0.11913337677233135"/>
    <limit lower="0.6" upper="0.78" effort="100" velocity="1"/>
  </joint>
  <joint name="pied4_bout" type="fixed">
    <origin xyz="0.0 1.1102230246251565e-16 0.0" rpy="0.8893617007429131 -0.08546633610930376 -0.5224061260216049"/>
    <parent link="pied4_tige"/><child link="pied4_rotule"/>
  </joint>
  <joint name="pied5_rot_a" type="revolute">
    <origin xyz="-0.32139380484326974 -0.38302222155948895 0.0" rpy="0.39300021104695837 0.8124183853789164 -0.22900843634830892"/>
    <parent link="socle"/><child link="pied5_croisillon"/>
    <axis xyz="-0.642007898655986 -0.750990566530993 0.15439892177338282"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied5_rot_b" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="3.0473517344997476 -0.8750053077080449 2.5781782016598664"/>
    <parent link="pied5_croisillon"/><child link="pied5_corps"/>
    <axis xyz="0.49508722694555424 0.17816265327091854 -0.850380330613795"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied5_verin" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="0.9756230046083325 -0.4499177764584698 1.5796451832375993"/>
    <parent link="pied5_corps"/><child link="pied5_tige"/>
    <axis xyz="0.3429065711705999 -0.13266949907874034 0.9299537017842439"/>
    <limit lower="0.6" upper="0.78" effort="100" velocity="1"/>
  </joint>
  <joint name="pied5_bout" type="fixed">
    <origin xyz="0.0 0.0 -1.1102230246251565e-16" rpy="1.408711320439817 1.339471727857958 -0.7323700907226418"/>
    <parent link="pied5_tige"/><child link="pied5_rotule"/>
  </joint>
  <joint name="pied6_rot_a" type="revolute">
    <origin xyz="-0.17101007166283427 -0.4698463103929542 0.0" rpy="0.21156124512251084 -0.06794410551778629 -0.9855953821743713"/>
    <parent link="socle"/><child link="pied6_croisillon"/>
    <axis xyz="0.23263208525118056 -0.7405648044750829 0.6304332504591343"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied6_rot_b" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.07590697334145302 -0.4814062873813256 -0.061340556118773204"/>
    <parent link="pied6_croisillon"/><child link="pied6_corps"/>
    <axis xyz="0.7631097525591859 0.15479107313557422 -0.6274577509494929"/>
    <limit lower="-0.7" upper="0.7" effort="100" velocity="1"/>
  </joint>
  <joint name="pied6_verin" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="-0.1495347385600492 0.1422259524022118 2.102850282152554"/>
    <parent link="pied6_corps"/><child link="pied6_tige"/>
    <axis xyz="0.33669003002521836 -0.758778561849182 0.5575795169836361"/>
    <limit lower="0.6" upper="0.78" effort="100" velocity="1"/>
  </joint>
  <joint name="pied6_bout" type="fixed">
    <origin xyz="-5.551115123125783e-17 1.1102230246251565e-16 -8.326672684688674e-17" rpy="1.4223783292177021 -1.0566159385802516 -1.1662958987876482"/>
    <parent link="pied6_tige"/><child link="pied6_rotule"/>
  </joint>
  <joint name="plateau_rotule_2" type="fixed">
    <origin xyz="0.1928362829059618 0.2298133329356934 0.0" rpy="0.4734652926872121 0.4438580769496766 0.8065993411958915"/>
    <parent link="plateau"/><child link="plateau_rotule_2"/>
  </joint>
  <joint name="plateau_rotule_3" type="fixed">
    <origin xyz="0.10260604299770064 0.2819077862357725 0.0" rpy="-0.5820775104738507 1.072246392778517 -1.1767996272778918"/>
    <parent link="plateau"/><child link="plateau_rotule_3"/>
  </joint>
  <joint name="plateau_rotule_4" type="fixed">
    <origin xyz="-0.2954423259036624 0.05209445330007908 0.0" rpy="0.9143528818648319 0.5198369212554139 -0.8860170754477856"/>
    <parent link="plateau"/><child link="plateau_rotule_4"/>
  </joint>
  <joint name="plateau_rotule_5" type="fixed">
    <origin xyz="-0.2954423259036624 -0.05209445330007914 0.0" rpy="-1.0791775383421558 -0.1117471212480674 -0.26672776126300857"/>
    <parent link="plateau"/><child link="plateau_rotule_5"/>
  </joint>
  <joint name="plateau_rotule_6" type="fixed">
    <origin xyz="0.1026060429977007 -0.2819077862357725 0.0" rpy="0.7729782608458273 0.8233514195725591 -0.7870225612653212"/>
    <parent link="plateau"/><child link="plateau_rotule_6"/>
  </joint>
</robot>
