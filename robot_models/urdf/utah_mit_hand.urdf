<?xml version="1.0"?>
<!--
  A Utah/MIT-style dextrous hand: three fingers (index, middle, ring) and an opposed thumb,
  each with four revolute joints (abduction, then proximal, medial and distal flexion).

  The dimensions APPROXIMATE the published hand (S.C. Jacobsen et al., "Design of the
  Utah/MIT Dextrous Hand", ICRA 1986, and the photographs and figures of that paper):
  phalanges of about 1.7 in, 1.3 in and 1.0 in (43, 33 and 25 mm to the fingertip centre),
  a 3/8 in (9.5 mm) fingertip radius, fingers 30 mm apart on a palm 90 mm wide and 100 mm
  long, abduction of +-30 deg and flexions of -10..90, 0..90 and 0..90 deg. They are not
  taken from the manufacturer's drawings; treat them as a plausible stand-in, not as data.

  Units are SI (m, rad). Palm frame "palm": origin at the centre of the palm face, x out of
  the palm (toward a grasped object), z along the extended fingers, y = z cross x (toward
  the index finger). Each finger's "<finger>_tip" frame sits at the centre of its
  fingertip sphere; positive flexion curls a finger toward +x.
-->
<robot name="utah_mit_hand">
  <link name="palm">
    <visual><origin xyz="-0.015 0 0"/><geometry><box size="0.03 0.09 0.1"/></geometry></visual>
    <collision><origin xyz="-0.015 0 0"/><geometry><box size="0.03 0.09 0.1"/></geometry></collision>
    <inertial><mass value="0.4"/><origin xyz="0 0 0"/><inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0004"/></inertial>
  </link>
  <joint name="index_abduction" type="revolute">
    <parent link="palm"/><child link="index_abduction_link"/>
    <origin xyz="0 0.03 0.05" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523598775598" upper="0.523598775598" effort="5" velocity="6"/>
  </joint>
  <link name="index_abduction_link">
    <inertial><mass value="0.005"/><origin xyz="0 0 0"/><inertia ixx="5e-08" ixy="0" ixz="0" iyy="5e-08" iyz="0" izz="5e-08"/></inertial>
  </link>
  <joint name="index_proximal" type="revolute">
    <parent link="index_abduction_link"/><child link="index_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.174533" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="index_proximal_link">
    <visual><origin xyz="0 0 0.0215"/><geometry><cylinder radius="0.0085" length="0.043"/></geometry></visual>
    <collision><origin xyz="0 0 0.0215"/><geometry><cylinder radius="0.0085" length="0.043"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="index_medial" type="revolute">
    <parent link="index_proximal_link"/><child link="index_medial_link"/>
    <origin xyz="0 0 0.043" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="index_medial_link">
    <visual><origin xyz="0 0 0.0165"/><geometry><cylinder radius="0.0085" length="0.033"/></geometry></visual>
    <collision><origin xyz="0 0 0.0165"/><geometry><cylinder radius="0.0085" length="0.033"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="index_distal" type="revolute">
    <parent link="index_medial_link"/><child link="index_distal_link"/>
    <origin xyz="0 0 0.033" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="index_distal_link">
    <visual><origin xyz="0 0 0.0125"/><geometry><cylinder radius="0.0085" length="0.025"/></geometry></visual>
    <collision><origin xyz="0 0 0.00775"/><geometry><cylinder radius="0.0085" length="0.0155"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="index_tip_joint" type="fixed">
    <parent link="index_distal_link"/><child link="index_tip"/><origin xyz="0 0 0.025"/>
  </joint>
  <link name="index_tip">
    <visual><geometry><sphere radius="0.0095"/></geometry></visual>
    <collision><geometry><sphere radius="0.0095"/></geometry></collision>
    <inertial><mass value="0.005"/><origin xyz="0 0 0"/><inertia ixx="1.805e-07" ixy="0" ixz="0" iyy="1.805e-07" iyz="0" izz="1.805e-07"/></inertial>
  </link>
  <joint name="middle_abduction" type="revolute">
    <parent link="palm"/><child link="middle_abduction_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523598775598" upper="0.523598775598" effort="5" velocity="6"/>
  </joint>
  <link name="middle_abduction_link">
    <inertial><mass value="0.005"/><origin xyz="0 0 0"/><inertia ixx="5e-08" ixy="0" ixz="0" iyy="5e-08" iyz="0" izz="5e-08"/></inertial>
  </link>
  <joint name="middle_proximal" type="revolute">
    <parent link="middle_abduction_link"/><child link="middle_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.174533" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="middle_proximal_link">
    <visual><origin xyz="0 0 0.0215"/><geometry><cylinder radius="0.0085" length="0.043"/></geometry></visual>
    <collision><origin xyz="0 0 0.0215"/><geometry><cylinder radius="0.0085" length="0.043"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="middle_medial" type="revolute">
    <parent link="middle_proximal_link"/><child link="middle_medial_link"/>
    <origin xyz="0 0 0.043" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="middle_medial_link">
    <visual><origin xyz="0 0 0.0165"/><geometry><cylinder radius="0.0085" length="0.033"/></geometry></visual>
    <collision><origin xyz="0 0 0.0165"/><geometry><cylinder radius="0.0085" length="0.033"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="middle_distal" type="revolute">
    <parent link="middle_medial_link"/><child link="middle_distal_link"/>
    <origin xyz="0 0 0.033" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="middle_distal_link">
    <visual><origin xyz="0 0 0.0125"/><geometry><cylinder radius="0.0085" length="0.025"/></geometry></visual>
    <collision><origin xyz="0 0 0.00775"/><geometry><cylinder radius="0.0085" length="0.0155"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="middle_tip_joint" type="fixed">
    <parent link="middle_distal_link"/><child link="middle_tip"/><origin xyz="0 0 0.025"/>
  </joint>
  <link name="middle_tip">
    <visual><geometry><sphere radius="0.0095"/></geometry></visual>
    <collision><geometry><sphere radius="0.0095"/></geometry></collision>
    <inertial><mass value="0.005"/><origin xyz="0 0 0"/><inertia ixx="1.805e-07" ixy="0" ixz="0" iyy="1.805e-07" iyz="0" izz="1.805e-07"/></inertial>
  </link>
  <joint name="ring_abduction" type="revolute">
    <parent link="palm"/><child link="ring_abduction_link"/>
    <origin xyz="0 -0.03 0.05" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523598775598" upper="0.523598775598" effort="5" velocity="6"/>
  </joint>
  <link name="ring_abduction_link">
    <inertial><mass value="0.005"/><origin xyz="0 0 0"/><inertia ixx="5e-08" ixy="0" ixz="0" iyy="5e-08" iyz="0" izz="5e-08"/></inertial>
  </link>
  <joint name="ring_proximal" type="revolute">
    <parent link="ring_abduction_link"/><child link="ring_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.174533" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="ring_proximal_link">
    <visual><origin xyz="0 0 0.0215"/><geometry><cylinder radius="0.0085" length="0.043"/></geometry></visual>
    <collision><origin xyz="0 0 0.0215"/><geometry><cylinder radius="0.0085" length="0.043"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="ring_medial" type="revolute">
    <parent link="ring_proximal_link"/><child link="ring_medial_link"/>
    <origin xyz="0 0 0.043" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="ring_medial_link">
    <visual><origin xyz="0 0 0.0165"/><geometry><cylinder radius="0.0085" length="0.033"/></geometry></visual>
    <collision><origin xyz="0 0 0.0165"/><geometry><cylinder radius="0.0085" length="0.033"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="ring_distal" type="revolute">
    <parent link="ring_medial_link"/><child link="ring_distal_link"/>
    <origin xyz="0 0 0.033" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="ring_distal_link">
    <visual><origin xyz="0 0 0.0125"/><geometry><cylinder radius="0.0085" length="0.025"/></geometry></visual>
    <collision><origin xyz="0 0 0.00775"/><geometry><cylinder radius="0.0085" length="0.0155"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="ring_tip_joint" type="fixed">
    <parent link="ring_distal_link"/><child link="ring_tip"/><origin xyz="0 0 0.025"/>
  </joint>
  <link name="ring_tip">
    <visual><geometry><sphere radius="0.0095"/></geometry></visual>
    <collision><geometry><sphere radius="0.0095"/></geometry></collision>
    <inertial><mass value="0.005"/><origin xyz="0 0 0"/><inertia ixx="1.805e-07" ixy="0" ixz="0" iyy="1.805e-07" iyz="0" izz="1.805e-07"/></inertial>
  </link>
  <joint name="thumb_abduction" type="revolute">
    <parent link="palm"/><child link="thumb_abduction_link"/>
    <origin xyz="0.015 0 -0.03" rpy="3.14159265359 -1.57079632679 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523598775598" upper="0.523598775598" effort="5" velocity="6"/>
  </joint>
  <link name="thumb_abduction_link">
    <inertial><mass value="0.005"/><origin xyz="0 0 0"/><inertia ixx="5e-08" ixy="0" ixz="0" iyy="5e-08" iyz="0" izz="5e-08"/></inertial>
  </link>
  <joint name="thumb_proximal" type="revolute">
    <parent link="thumb_abduction_link"/><child link="thumb_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.174533" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="thumb_proximal_link">
    <visual><origin xyz="0 0 0.0215"/><geometry><cylinder radius="0.0085" length="0.043"/></geometry></visual>
    <collision><origin xyz="0 0 0.0215"/><geometry><cylinder radius="0.0085" length="0.043"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="thumb_medial" type="revolute">
    <parent link="thumb_proximal_link"/><child link="thumb_medial_link"/>
    <origin xyz="0 0 0.043" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="thumb_medial_link">
    <visual><origin xyz="0 0 0.0165"/><geometry><cylinder radius="0.0085" length="0.033"/></geometry></visual>
    <collision><origin xyz="0 0 0.0165"/><geometry><cylinder radius="0.0085" length="0.033"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="thumb_distal" type="revolute">
    <parent link="thumb_medial_link"/><child link="thumb_distal_link"/>
    <origin xyz="0 0 0.033" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57079632679" effort="5" velocity="6"/>
  </joint>
  <link name="thumb_distal_link">
    <visual><origin xyz="0 0 0.0125"/><geometry><cylinder radius="0.0085" length="0.025"/></geometry></visual>
    <collision><origin xyz="0 0 0.00775"/><geometry><cylinder radius="0.0085" length="0.0155"/></geometry></collision>
    <inertial><mass value="0.02"/><origin xyz="0 0 0"/><inertia ixx="8e-07" ixy="0" ixz="0" iyy="8e-07" iyz="0" izz="8e-07"/></inertial>
  </link>
  <joint name="thumb_tip_joint" type="fixed">
    <parent link="thumb_distal_link"/><child link="thumb_tip"/><origin xyz="0 0 0.025"/>
  </joint>
  <link name="thumb_tip">
    <visual><geometry><sphere radius="0.0095"/></geometry></visual>
    <collision><geometry><sphere radius="0.0095"/></geometry></collision>
    <inertial><mass value="0.005"/><origin xyz="0 0 0"/><inertia ixx="1.805e-07" ixy="0" ixz="0" iyy="1.805e-07" iyz="0" izz="1.805e-07"/></inertial>
  </link>
</robot>
