<?xml version="1.0"?>
<!-- Synthetic 7-DOF test arm for trackctl's Pinocchio oracle test: skewed joint axes,
     full inertia tensors, a prismatic joint (joint 4) and a massive link fixed mid-chain. -->
<robot name="test7">
  <link name="base"/>
  <link name="link1">
    <inertial><mass value="2.0547"/><origin xyz="0.0341 0.0025 0.0633" rpy="0.0982 0.9618 -0.5910"/><inertia ixx="0.02476" ixy="-0.00135" ixz="-0.00217" iyy="0.03046" iyz="0.00173" izz="0.03651"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="-0.1857 -0.1260 0.2641" rpy="-1.2887 -1.1107 1.3450"/><axis xyz="0.0187 0.7429 0.6691"/><limit effort="100" lower="-3" upper="3" velocity="3"/></joint>
  <link name="link2">
    <inertial><mass value="1.1929"/><origin xyz="0.0803 -0.0566 -0.0934" rpy="-0.5985 -0.3085 -0.0622"/><inertia ixx="0.01332" ixy="-0.00211" ixz="0.00104" iyy="0.04584" iyz="-0.00179" izz="0.02720"/></inertial>
  </link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0.0958 -0.0823 0.2011" rpy="1.1020 -1.1137 -0.0988"/><axis xyz="0.1906 -0.3236 -0.9268"/><limit effort="100" lower="-3" upper="3" velocity="3"/></joint>
  <link name="link3">
    <inertial><mass value="0.5851"/><origin xyz="-0.0951 0.0678 -0.0067" rpy="-0.7456 0.4785 -0.6087"/><inertia ixx="0.04384" ixy="-0.00110" ixz="-0.00246" iyy="0.03352" iyz="-0.00196" izz="0.02235"/></inertial>
  </link>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="-0.1916 -0.1201 0.2982" rpy="-0.1209 0.5731 -1.3360"/><axis xyz="-0.3249 -0.4116 -0.8515"/><limit effort="100" lower="-3" upper="3" velocity="3"/></joint>
  <link name="fixed_mid">
    <inertial><mass value="1.2000"/><origin xyz="-0.0814 -0.0964 -0.0414" rpy="0.4542 -0.0136 0.7058"/><inertia ixx="0.01248" ixy="-0.00284" ixz="0.00183" iyy="0.03394" iyz="-0.00186" izz="0.04583"/></inertial>
  </link>
  <joint name="fix3" type="fixed"><parent link="link3"/><child link="fixed_mid"/><origin xyz="0.05 0.02 0.1" rpy="0.3 -0.2 0.5"/></joint>
  <link name="link4">
    <inertial><mass value="0.6000"/><origin xyz="0.0323 0.0385 0.0562" rpy="0.8550 -0.7005 0.2523"/><inertia ixx="0.01270" ixy="0.00207" ixz="0.00145" iyy="0.02616" iyz="0.00027" izz="0.01980"/></inertial>
  </link>
  <joint name="j4" type="prismatic"><parent link="fixed_mid"/><child link="link4"/><origin xyz="0.2892 0.2705 -0.0297" rpy="-0.1920 -0.5570 0.7395"/><axis xyz="0.8809 0.4639 -0.0936"/><limit effort="100" lower="-3" upper="3" velocity="3"/></joint>
  <link name="link5">
    <inertial><mass value="0.8600"/><origin xyz="-0.0003 -0.0843 0.0222" rpy="-0.5367 -0.9227 -0.7695"/><inertia ixx="0.01977" ixy="0.00222" ixz="0.00082" iyy="0.02429" iyz="-0.00204" izz="0.01244"/></inertial>
  </link>
  <joint name="j5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="0.2473 0.1796 -0.1823" rpy="-0.4218 -1.0108 1.4964"/><axis xyz="-0.2383 -0.8591 0.4530"/><limit effort="100" lower="-3" upper="3" velocity="3"/></joint>
  <link name="link6">
    <inertial><mass value="0.7892"/><origin xyz="0.0613 0.0367 -0.0712" rpy="-0.0701 -0.9014 0.6038"/><inertia ixx="0.01345" ixy="0.00244" ixz="0.00120" iyy="0.03246" iyz="-0.00260" izz="0.04854"/></inertial>
  </link>
  <joint name="j6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0.1217 -0.0240 -0.1347" rpy="-0.5544 -0.3142 1.2379"/><axis xyz="-0.8826 -0.2876 -0.3719"/><limit effort="100" lower="-3" upper="3" velocity="3"/></joint>
  <link name="link7">
    <inertial><mass value="1.2146"/><origin xyz="-0.0419 0.0598 -0.0170" rpy="0.1065 0.3467 0.0368"/><inertia ixx="0.03423" ixy="0.00074" ixz="-0.00086" iyy="0.03410" iyz="0.00141" izz="0.01959"/></inertial>
  </link>
  <joint name="j7" type="revolute"><parent link="link6"/><child link="link7"/><origin xyz="-0.0664 0.1949 -0.0754" rpy="-1.0863 -0.3288 -0.0065"/><axis xyz="-0.8975 -0.4349 -0.0735"/><limit effort="100" lower="-3" upper="3" velocity="3"/></joint>
  <link name="flange"/>
  <joint name="to_flange" type="fixed"><parent link="link7"/><child link="flange"/><origin xyz="0.0 0.01 0.08" rpy="0.1 0.2 0.3"/></joint>
</robot>
