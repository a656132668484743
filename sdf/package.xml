<?xml version="1.0"?>
<package format="2">
  <name>multifingan_sdf</name>
  <version>0.1.0</version>
  <description>
    Models of the Multi-FinGAN grasping cell (Panda arm, Barrett BH8-282 hand, adapter, table,
    RealSense D435, ChArUco board), authored by this project. Referenced as
    package://multifingan_sdf/...
  </description>
  <maintainer email="maintainers@example.invalid">Multi-FinGAN stack maintainers</maintainer>
  <license>BSD-3-Clause</license>
</package>
