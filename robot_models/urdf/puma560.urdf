<?xml version="1.0"?>
<!--
  PUMA 560, kinematics of the standard Denavit-Hartenberg model of P.I. Corke and
  B. Armstrong-Helouvry, "A search for consensus among model parameters reported for the
  PUMA 560 robot" (ICRA 1994), as in Corke's Robotics Toolbox (mdl_puma560):

     link   d [m]     a [m]     alpha [rad]   limits [deg]
       1    0         0         pi/2          -160 .. 160
       2    0         0.4318    0             -45  .. 225
       3    0.15005   0.0203    -pi/2         -225 .. 45
       4    0.4318    0         pi/2          -110 .. 170
       5    0         0         -pi/2         -100 .. 100
       6    0         0         0             -266 .. 266

  Frames follow the DH convention: joint i rotates about z of DH frame i-1, and the
  origin of joint i+1 is Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i) in joint i's frame, so at
  any q the pose of "flange" in "base_link" is the product of the six standard DH
  transforms A_i = Rot_z(q_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i). The zero
  configuration is the DH zero. "base_link" is DH frame 0 (at the shoulder).
  Link geometry below is only for drawing.
-->
<robot name="puma560">
  <link name="base_link"><visual><origin xyz="0 0 -0.33"/><geometry><cylinder radius="0.08" length="0.66"/></geometry></visual></link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.79253" upper="2.79253" effort="100" velocity="2"/>
  </joint>
  <link name="link1">
    <inertial><mass value="1"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0" rpy="1.57079632679 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="3.92699" effort="100" velocity="2"/>
  </joint>
  <link name="link2">
    <inertial><mass value="1"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.92699" upper="0.785398" effort="100" velocity="2"/>
  </joint>
  <link name="link3">
    <inertial><mass value="1"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.57079632679 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.91986" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link4">
    <inertial><mass value="1"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.4318" rpy="1.57079632679 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.74533" upper="1.74533" effort="100" velocity="2"/>
  </joint>
  <link name="link5">
    <inertial><mass value="1"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0" rpy="-1.57079632679 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-4.64258" upper="4.64258" effort="100" velocity="2"/>
  </joint>
  <link name="link6">
    <inertial><mass value="1"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="link6"/><child link="flange"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="flange"/>
</robot>
