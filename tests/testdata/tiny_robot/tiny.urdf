<?xml version="1.0"?>
<!-- A tiny robot for `planner robot check` tests (tests/robot_check.rs), with known answers:
     - `blade_a` and `blade_b` overlap by construction: boxes 0.10 m wide whose centres are
       0.05 m apart along x, each turning about its own vertical axis, so they overlap at every
       configuration (by 0.05 m at zero);
     - `arm` hangs from `base` through the fixed link `mount` (no shape): adjacent through it;
     - `leg` hangs from `base` through the massless moving link `hinge` (no shape): adjacent
       through it, and not parent-child bodies, so the check suggests ignoring `base`–`leg`. -->
<robot name="tiny">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision>
  </link>
  <link name="mount"/>
  <joint name="mount_fixed" type="fixed">
    <parent link="base"/><child link="mount"/><origin xyz="0 0 0.05"/>
  </joint>
  <link name="arm">
    <inertial><origin xyz="0 0 0.15"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.04 0.04 0.2"/></geometry></collision>
  </link>
  <joint name="arm_yaw" type="revolute">
    <parent link="mount"/><child link="arm"/><origin xyz="0 0 0.01"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
  <link name="hinge"/>
  <joint name="hinge_roll" type="revolute">
    <parent link="base"/><child link="hinge"/><origin xyz="0 -0.3 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="2"/>
  </joint>
  <link name="leg">
    <inertial><origin xyz="0 -0.1 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 -0.1 0"/><geometry><box size="0.04 0.1 0.04"/></geometry></collision>
  </link>
  <joint name="leg_pitch" type="revolute">
    <parent link="hinge"/><child link="leg"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="2"/>
  </joint>
  <link name="blade_a">
    <inertial><origin xyz="0 0 0"/><mass value="0.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.1 0.1 0.02"/></geometry></collision>
  </link>
  <joint name="blade_a_yaw" type="revolute">
    <parent link="base"/><child link="blade_a"/><origin xyz="0.3 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
  <link name="blade_b">
    <inertial><origin xyz="0 0 0"/><mass value="0.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.1 0.1 0.02"/></geometry></collision>
  </link>
  <joint name="blade_b_yaw" type="revolute">
    <parent link="base"/><child link="blade_b"/><origin xyz="0.35 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
</robot>
