<?xml version="1.0"?>
<!-- Franka Hand (Franka Emika / Franka Robotics), written for girth from the maker's figures:
     stroke 80 mm (0-40 mm per finger), continuous grasping force 70 N, mass 0.73 kg; the flange-to-
     finger-joint offset 58.4 mm and the standard fingertip (17.5 x 17.5 mm pad at the tip of a
     53.8 mm finger, TCP 103.4 mm from the flange) as in franka_description.
     Collision geometry: the hand body and the finger bodies are convex polytopes fitted to the upstream
     franka_description collision meshes (meshes/fit_franka_hand.py; each holds the upstream mesh's
     convex hull, and is at most 3.8 mm / 1.4 mm bigger anywhere), the pads 17.5 mm boxes.
     Frame: the hand flange, +z toward the fingers, fingers close along y. -->
<robot name="franka_hand">
  <link name="hand">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.63"/>
      <inertia ixx="0.0023" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0024"/>
    </inertial>
    <collision>
      <!-- the hand body: 63 x 208 mm at the flange, tapering to 35 mm across at its face 66 mm
           beyond the flange (the fingers slide out of it from 58.4 mm) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/franka_hand_body.stl"/></geometry>
    </collision>
  </link>
  <link name="left_finger">
    <inertial>
      <origin xyz="0 0.012 0.025" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.2e-5" ixy="0" ixz="0" iyy="1.0e-5" iyz="0" izz="4.5e-6"/>
    </inertial>
    <collision>
      <!-- finger body, 21 x 26.4 mm at its base tapering to the tip; its inner side 0.6 mm
           behind the pad -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/franka_finger_body.stl"/></geometry>
    </collision>
    <collision>
      <!-- fingertip: 17.5 mm wide pad from z = 36.3 to 53.8 mm, its inner face on the joint axis -->
      <origin xyz="0 0.006 0.04505" rpy="0 0 0"/>
      <geometry><box size="0.0175 0.012 0.0175"/></geometry>
    </collision>
  </link>
  <link name="right_finger">
    <inertial>
      <origin xyz="0 -0.012 0.025" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.2e-5" ixy="0" ixz="0" iyy="1.0e-5" iyz="0" izz="4.5e-6"/>
    </inertial>
    <collision>
      <!-- the left finger's body turned half a turn about z, as upstream -->
      <origin xyz="0 0 0" rpy="0 0 3.14159265359"/>
      <geometry><mesh filename="meshes/franka_finger_body.stl"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.006 0.04505" rpy="0 0 0"/>
      <geometry><box size="0.0175 0.012 0.0175"/></geometry>
    </collision>
  </link>
  <joint name="finger_joint1" type="prismatic">
    <parent link="hand"/>
    <child link="left_finger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="70" velocity="0.1"/>
  </joint>
  <joint name="finger_joint2" type="prismatic">
    <parent link="hand"/>
    <child link="right_finger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="70" velocity="0.1"/>
    <mimic joint="finger_joint1" multiplier="1" offset="0"/>
  </joint>
</robot>
