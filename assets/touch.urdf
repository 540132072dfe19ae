<?xml version="1.0"?>
<!--
  Geomagic Touch (3D Systems), first three joints, for simbench.

  Frames (z up, x forward, metres, kilograms):
    base       fixed on the desk; the yaw axis is its z axis.
    turret     joint 1 (base yaw, +z).                       θ1 = q1
    upper_arm  joint 2 (shoulder pitch) at the shoulder, axis −y: positive lifts the
               elbow. At q = 0 the upper arm points along +x (horizontal).  θ2 = q2
    forearm    joint 3 (elbow pitch) at the elbow, axis −y; at q = 0 it points straight
               down (−z). The Touch reads the forearm's ABSOLUTE angle (it is driven
               through a parallelogram from the turret): θ3 = q2 + q3.
  The tool point (stylus or eraser tip) lies on the forearm's −z axis; sim/ adds it.

  Link lengths: 0.134 m (shoulder→elbow) and 0.133 m (elbow→gimbal), the public
  figures for the Touch. Shoulder height above the desk: 0.14 m (product drawings,
  approximate: it only places the workspace).

  Masses and inertias are chosen, not measured: with the rotor inertias of
  assets/touch.toml they reproduce the paper's Table I (per-axis inertia J1..J3 at the
  reset pose q = 0 and gravity coefficients G1..G3 of the model in control/src/params.rs):
    forearm + gimbal: m3 = 0.085 kg, CoM 0.0979 m below the elbow    → G3 = m3·g·0.0979 = 81.6 mN·m
                      Iyy = 2.46e-4 kg·m²                            → J3 = Iyy + m3·0.0979² = 1.06e-3
    upper arm assembly (link, capstan sector, parallelogram coupler):
                      m2 = 0.12 kg, CoM 0.0104 m ahead of and 0.0438 m below the link line
                      → G1 = g·(m2·0.0104 + m3·0.134) = 124 mN·m, G2 = g·m2·0.0438 = 51.6 mN·m
                      Iyy = 8.0e-4 kg·m²  → J2 = Iyy + m2·|c2|² + m3·0.134² + rotor 7.9e-4 = 3.36e-3
    turret:           Izz = 4.0e-4 kg·m²  → J1 (q = 0) = 2.66e-3 + rotor 8.3e-4 = 3.49e-3
  tests/ checks these against the Rapier model.
-->
<robot name="geomagic_touch">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.03"/>
      <mass value="1.0"/>
      <inertia ixx="2e-3" ixy="0" ixz="0" iyy="2e-3" iyz="0" izz="2e-3"/>
    </inertial>
  </link>
  <link name="turret">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="4.0e-4" ixy="0" ixz="0" iyy="4.0e-4" iyz="0" izz="4.0e-4"/>
    </inertial>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.010418 0 -0.043833"/>
      <mass value="0.12"/>
      <inertia ixx="2.0e-4" ixy="0" ixz="0" iyy="8.0e-4" iyz="0" izz="7.0e-4"/>
    </inertial>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.097859"/>
      <mass value="0.085"/>
      <inertia ixx="2.46e-4" ixy="0" ixz="0" iyy="2.46e-4" iyz="0" izz="2.0e-5"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="turret"/>
    <origin xyz="0 0 0.14" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="0.35" velocity="20"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3" upper="1.75" effort="0.35" velocity="20"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.134 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.2" upper="2.0" effort="0.35" velocity="20"/>
  </joint>
</robot>
