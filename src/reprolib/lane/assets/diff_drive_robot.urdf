<?xml version="1.0"?>
<!--
  Small differential-drive robot of reprolib.lane (stand-in for the robots of report R2's Webots world,
  whose model the report does not give). All numbers are ours.

  Size: chassis box 0.12 m long x 0.07 m wide x 0.04 m high; with the wheels 0.094 m wide overall.
  Frame: x forward, y left, z up. The base-link frame (the pose reprolib.lane reports) is the midpoint of
  the wheel axle at wheel-centre height (0.025 m above the ground when resting); the chassis box is
  centred on it in x and y, so the footprint spans x in [-0.06, 0.06], y in [-0.047, 0.047].

  Drive: two wheels (solid cylinders, radius 0.025 m, width 0.01 m, 0.02 kg each) on continuous joints
  about +y at y = +-0.042 m (axle track 0.084 m); positive rotation drives forward. They are
  velocity-controlled by reprolib.lane.simulator.
  Support: a ball caster, modelled as a frictionless sphere (radius 0.01 m) that is part of the chassis
  (the simulator sets the chassis friction to 0), 0.05 m behind the axle.
  Mass: chassis 0.25 kg with its centre of mass 0.015 m behind the axle (so the caster carries ~30 %
  of the weight and the robot cannot pitch forward), 0.29 kg in all.
  No joint damping or friction here: the simulator states the losses.
-->
<robot name="diff_drive_robot">
  <material name="body"><color rgba="0.85 0.45 0.1 1"/></material>
  <material name="tyre"><color rgba="0.08 0.08 0.08 1"/></material>

  <link name="chassis">
    <inertial>
      <origin xyz="-0.015 0 0.005" rpy="0 0 0"/>
      <mass value="0.25"/>
      <!-- a 0.25 kg box 0.12 x 0.07 x 0.04 m about its centre -->
      <inertia ixx="1.354e-4" ixy="0" ixz="0" iyy="3.333e-4" iyz="0" izz="4.021e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.12 0.07 0.04"/></geometry>
      <material name="body"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.12 0.07 0.04"/></geometry>
    </collision>
    <!-- ball caster -->
    <visual>
      <origin xyz="-0.05 0 -0.015" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="-0.05 0 -0.015" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>

  <link name="left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <!-- solid cylinder r 0.025 m, width 0.01 m; axis along y -->
      <inertia ixx="3.292e-6" ixy="0" ixz="0" iyy="6.25e-6" iyz="0" izz="3.292e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.025" length="0.01"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.025" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="chassis"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.042 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="3.292e-6" ixy="0" ixz="0" iyy="6.25e-6" iyz="0" izz="3.292e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.025" length="0.01"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.025" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="chassis"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.042 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
</robot>
