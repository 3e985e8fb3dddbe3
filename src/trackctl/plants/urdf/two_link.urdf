<?xml version="1.0"?>
<!--
  Two-link planar arm in a vertical plane (x horizontal, y up; joints about z), with the
  inertial parameters of trackctl's planar2 defaults (003 line 60, Slotine & Li): m1 = 1 kg,
  l1 = 1 m, lc1 = 0.5 m, I1 = 0.12 kg m2; m2 = 2 kg, lc2 = 0.6 m at δ2 = 30° clockwise from the
  link axis, I2 = 0.25 kg m2; link 2 is 1 m long. Written for trackctl: the registry's
  example of the serial plant, and a cross-check of SerialArm against planar2's closed form.
-->
<robot name="two_link">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <mass value="1.0"/>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.12"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <mass value="2.0"/>
      <origin xyz="0.5196152422706632 -0.3 0" rpy="0 0 0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.25"/>
    </inertial>
  </link>
  <link name="flange"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="to_flange" type="fixed">
    <parent link="link2"/>
    <child link="flange"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>
</robot>
