<?xml version="1.0"?>
<!--
  ABB CRB 15000 (GoFa, 5 kg / 0.95 m) for crb_stability - kinematics and rigid-body inertials.

  Provenance (also in doc/model.md, "The CRB 15000 as a URDF") -
  [RI]  kinematics, axis directions and limits - ROS-Industrial abb_experimental,
        abb_crb15000_support/urdf/crb15000_5_95_macro.xacro (joint origins, axes, limits in
        degrees; velocity limits = the datasheet's axis speeds). Effort limits there are 0
        (unknown) - kept.
  [T1]  each link a hollow cylinder of Mustary et al. (2023), Table 1 - mass m, inner and outer
        diameters d and D, length L. Inertia about its centre - axial 1/2 m (r1^2 + r2^2),
        transverse 1/12 m (3 (r1^2 + r2^2) + L^2), r1 = d/2, r2 = D/2.
  [ASSUMED] where each tube lies (the paper gives no placement) - along the segment from its
        joint to the next joint, as each link's comment says. The base (fixed) has no mass.
  No visual or collision geometry (not needed to monitor; ABB's meshes are in abb_experimental).
-->
<robot name="abb_crb15000_5_95">
  <link name="base_link"/>
  <!-- link_1 [T1] - m 4.21 kg, d 0.103 m, D 0.135 m, L 0.265 m; [ASSUMED] the column from the base to the shoulder, coaxial with axis 1, below joint_1's frame (joint_1 sits at the shoulder height, 0.265 m - ROS-Industrial's convention) -->
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 -0.1325" rpy="0 0 0"/>
      <mass value="4.21"/>
      <inertia ixx="0.03222421708" ixy="0" ixz="0" iyy="0.03222421708" iyz="0" izz="0.0151738925"/>
    </inertial>
  </link>
  <!-- link_2 [T1] - m 6.76 kg, d 0.0985 m, D 0.13 m, L 0.444 m; [ASSUMED] the upper arm, joint_2 to joint_3 (0.444 m up) -->
  <link name="link_2">
    <inertial>
      <origin xyz="0 0 0.222" rpy="0 0 0"/>
      <mass value="6.76"/>
      <inertia ixx="0.1222927306" ixy="0" ixz="0" iyy="0.1222927306" iyz="0" izz="0.02247890125"/>
    </inertial>
  </link>
  <!-- link_3 [T1] - m 1.67 kg, d 0.0985 m, D 0.13 m, L 0.11 m; [ASSUMED] the elbow, joint_3 to joint_4 (0.110 m up) -->
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <mass value="1.67"/>
      <inertia ixx="0.00446052651" ixy="0" ixz="0" iyy="0.00446052651" iyz="0" izz="0.005553219688"/>
    </inertial>
  </link>
  <!-- link_4 [T1] - m 7.2 kg, d 0.0985 m, D 0.13 m, L 0.47 m; [ASSUMED] the forearm, joint_4 to joint_5 (0.470 m along x) -->
  <link name="link_4">
    <inertial>
      <origin xyz="0.235 0 0" rpy="0 0 0"/>
      <mass value="7.2"/>
      <inertia ixx="0.023942025" ixy="0" ixz="0" iyy="0.1445110125" iyz="0" izz="0.1445110125"/>
    </inertial>
  </link>
  <!-- link_5 [T1] - m 1.2 kg, d 0.074 m, D 0.105 m, L 0.101 m; [ASSUMED] the wrist, joint_5 towards joint_6 (0.101 m along x; the 0.080 m rise to joint_6 is L6) -->
  <link name="link_5">
    <inertial>
      <origin xyz="0.0505 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00247515" ixy="0" ixz="0" iyy="0.002257675" iyz="0" izz="0.002257675"/>
    </inertial>
  </link>
  <!-- link_6 [T1] - m 0.96 kg, d 0.074 m, D 0.105 m, L 0.08 m; [ASSUMED] the flange tube, coaxial with axis 6, its 0.080 m ending at the flange -->
  <link name="link_6">
    <inertial>
      <origin xyz="-0.04 0 0" rpy="0 0 0"/>
      <mass value="0.96"/>
      <inertia ixx="0.00198012" ixy="0" ixz="0" iyy="0.00150206" iyz="0" izz="0.00150206"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">  <!-- [RI] -->
    <origin xyz="0 0 0.265" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <limit effort="0" lower="-3.141592654" upper="3.141592654" velocity="2.181661565"/>
  </joint>
  <joint name="joint_2" type="revolute">  <!-- [RI] -->
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <limit effort="0" lower="-3.141592654" upper="3.141592654" velocity="2.181661565"/>
  </joint>
  <joint name="joint_3" type="revolute">  <!-- [RI] -->
    <origin xyz="0 0 0.444" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <limit effort="0" lower="-3.926990817" upper="1.483529864" velocity="2.443460953"/>
  </joint>
  <joint name="joint_4" type="revolute">  <!-- [RI] -->
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <limit effort="0" lower="-3.141592654" upper="3.141592654" velocity="3.490658504"/>
  </joint>
  <joint name="joint_5" type="revolute">  <!-- [RI] -->
    <origin xyz="0.47 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <limit effort="0" lower="-3.141592654" upper="3.141592654" velocity="3.490658504"/>
  </joint>
  <joint name="joint_6" type="revolute">  <!-- [RI] -->
    <origin xyz="0.101 0 0.08" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <limit effort="0" lower="-3.141592654" upper="3.141592654" velocity="3.490658504"/>
  </joint>
  <!-- ROS-Industrial frames [RI] - base (ABB's world), flange (end-effector mount), tool0 -->
  <link name="base"/>
  <joint name="base_link-base" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="base"/>
  </joint>
  <link name="flange"/>
  <joint name="joint_6-flange" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link_6"/>
    <child link="flange"/>
  </joint>
  <link name="tool0"/>
  <joint name="flange-tool0" type="fixed">
    <origin xyz="0 0 0" rpy="0 1.570796327 0"/>
    <parent link="flange"/>
    <child link="tool0"/>
  </joint>
</robot>
