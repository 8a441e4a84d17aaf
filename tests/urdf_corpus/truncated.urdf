<?xml version="1.0"?>
<robot name="t">
  <link name="base"/>
  <link name="a"><inertial><mass value="1