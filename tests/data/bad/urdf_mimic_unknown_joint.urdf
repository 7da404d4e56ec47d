<?xml version="1.0"?>
<robot name="bad">
  <link name="palm"/>
  <link name="left"/>
  <link name="right"/>
  <joint name="left_finger" type="prismatic">
    <parent link="palm"/>
    <child link="left"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04"/>
  </joint>
  <joint name="right_finger" type="prismatic">
    <parent link="palm"/>
    <child link="right"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04"/>
    <mimic joint="left_fingr"/>
  </joint>
</robot>
