<?xml version="1.0"?>
<!--
  Ackermann car of reprolib (stand-in for R3's V-REP "Manta"), built to the report's numbers:
  wheel radius 0.09 m, track 0.35 m, wheelbase 0.6 m (section 4.1).

  Frame: x forward, y left, z up. The chassis (base link) frame sits midway between the axles at axle
  height (0.09 m above the ground when the wheels touch it); its centre of mass is at that origin
  (50/50 axle load, low CoM: battery/motor mass under the deck), so PyBullet's base pose (which is the
  CoM frame) is this frame.

  Masses (ours; R3 gives none): chassis 16 kg, each wheel 1 kg (solid cylinder r 0.09 m, width 0.05 m),
  each steering knuckle 0.25 kg: 20.5 kg in all.

  Steering: each front wheel hangs on its own knuckle with a vertical hinge (revolute about +z) through
  the wheel centre (zero scrub radius); positive angles turn the wheel to the left. The two hinges are
  independent joints so the controller can set Ackermann angles (inner wheel turns more); limits
  +-40 deg cover the inner wheel at 30 deg bicycle-equivalent lock (34.8 deg).
  Drive: the rear wheels are driven (continuous joints about +y: positive rotation drives forward);
  the front wheels roll freely. No joint damping or friction here: losses are applied by
  reprolib.envs.car.CarSim, which states them. No suspension (the Manta has one).
-->
<robot name="ackermann_car">
  <material name="body"><color rgba="0.2 0.35 0.7 1"/></material>
  <material name="tyre"><color rgba="0.08 0.08 0.08 1"/></material>

  <link name="chassis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="16.0"/>
      <!-- a 16 kg box 0.8 x 0.24 x 0.10 m about its centre -->
      <inertia ixx="0.0901" ixy="0" ixz="0" iyy="0.8667" iyz="0" izz="0.9301"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.8 0.24 0.1"/></geometry>
      <material name="body"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.8 0.24 0.1"/></geometry>
    </collision>
  </link>

  <!-- rear (driven) wheels -->
  <link name="rear_left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.002233" ixy="0" ixz="0" iyy="0.00405" iyz="0" izz="0.002233"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.05"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="rear_left_wheel_joint" type="continuous">
    <parent link="chassis"/>
    <child link="rear_left_wheel"/>
    <origin xyz="-0.3 0.175 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="rear_right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.002233" ixy="0" ixz="0" iyy="0.00405" iyz="0" izz="0.002233"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.05"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="rear_right_wheel_joint" type="continuous">
    <parent link="chassis"/>
    <child link="rear_right_wheel"/>
    <origin xyz="-0.3 -0.175 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <!-- front left: steering knuckle + free wheel -->
  <link name="front_left_knuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
  </link>
  <joint name="front_left_steer_joint" type="revolute">
    <parent link="chassis"/>
    <child link="front_left_knuckle"/>
    <origin xyz="0.3 0.175 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6981317007977318" upper="0.6981317007977318" effort="50" velocity="10"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="front_left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.002233" ixy="0" ixz="0" iyy="0.00405" iyz="0" izz="0.002233"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.05"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="front_left_wheel_joint" type="continuous">
    <parent link="front_left_knuckle"/>
    <child link="front_left_wheel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <!-- front right: steering knuckle + free wheel -->
  <link name="front_right_knuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
  </link>
  <joint name="front_right_steer_joint" type="revolute">
    <parent link="chassis"/>
    <child link="front_right_knuckle"/>
    <origin xyz="0.3 -0.175 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6981317007977318" upper="0.6981317007977318" effort="50" velocity="10"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="front_right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.002233" ixy="0" ixz="0" iyy="0.00405" iyz="0" izz="0.002233"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.05"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="front_right_wheel_joint" type="continuous">
    <parent link="front_right_knuckle"/>
    <child link="front_right_wheel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
</robot>
