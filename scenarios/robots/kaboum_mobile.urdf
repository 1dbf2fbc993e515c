<?xml version="1.0"?>
<!-- KABouM's own mobile manipulator: a planar base (x, y, yaw) with the 6-DoF arm on top (primitive, primitive collision shapes), so scenarios
     run from a fresh clone. Tool frame tool0: z is the approach direction, fingers along y. -->
<robot name="kaboum_mobile">
  <link name="world_link"/>
  <joint name="base_x" type="prismatic">
    <parent link="world_link"/><child link="base_x_link"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="base_x_link"/>
  <joint name="base_y" type="prismatic">
    <parent link="base_x_link"/><child link="base_y_link"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="base_y_link"/>
  <joint name="base_yaw" type="revolute">
    <parent link="base_y_link"/><child link="base_link"/>
    <axis xyz="0 0 1"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/>
  </joint>
  <link name="base_link">
    <collision><origin xyz="0 0 0.2"/><geometry><box size="0.5 0.4 0.4"/></geometry></collision>
  </link>
  <joint name="shoulder_pan" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0.1 0 0.4"/><axis xyz="0 0 1"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/>
  </joint>
  <link name="shoulder_link">
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.06" length="0.1"/></geometry></collision>
  </link>
  <joint name="shoulder_lift" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/>
  </joint>
  <link name="upper_arm_link">
    <collision><origin xyz="0 0 0.2"/><geometry><box size="0.08 0.08 0.4"/></geometry></collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/>
  </joint>
  <link name="forearm_link">
    <collision><origin xyz="0 0 0.175"/><geometry><box size="0.07 0.07 0.35"/></geometry></collision>
  </link>
  <joint name="wrist_1" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="0 0 0.35"/><axis xyz="0 1 0"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/>
  </joint>
  <link name="wrist_1_link">
    <collision><origin xyz="0 0 0.04"/><geometry><box size="0.06 0.06 0.08"/></geometry></collision>
  </link>
  <joint name="wrist_2" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0 0.08"/><axis xyz="1 0 0"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/>
  </joint>
  <link name="wrist_2_link">
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.05 0.05 0.06"/></geometry></collision>
  </link>
  <joint name="wrist_3" type="revolute">
    <parent link="wrist_2_link"/><child link="hand_link"/>
    <origin xyz="0 0 0.06"/><axis xyz="0 0 1"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/>
  </joint>
  <link name="hand_link">
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.04 0.13 0.04"/></geometry></collision>
    <collision><origin xyz="0 0.055 0.07"/><geometry><box size="0.02 0.015 0.06"/></geometry></collision>
    <collision><origin xyz="0 -0.055 0.07"/><geometry><box size="0.02 0.015 0.06"/></geometry></collision>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="hand_link"/><child link="tool0"/><origin xyz="0 0 0.1"/>
  </joint>
  <link name="tool0"/>
</robot>
