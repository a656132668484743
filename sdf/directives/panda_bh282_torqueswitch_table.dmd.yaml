# Panda + adapter + Barrett BH8-282 (TorqueSwitch variant: independent distal joints, coupled by
# the simulated hand driver) on a table. Otherwise identical to panda_bh282_table.dmd.yaml: the
# Panda base (panda_link0) is the world origin on the table top; the arm starts at "ready".
directives:
- add_model:
    name: table
    file: package://multifingan_sdf/table/table.sdf
- add_weld:
    parent: world
    child: table::table_top
    X_PC:
      translation: [0.35, 0.0, 0.0]
- add_model:
    name: panda
    file: package://multifingan_sdf/panda/panda_arm.sdf
    default_joint_positions:
      panda_joint1: [0.0]
      panda_joint2: [-0.7853981633974483]
      panda_joint3: [0.0]
      panda_joint4: [-2.356194490192345]
      panda_joint5: [0.0]
      panda_joint6: [1.5707963267948966]
      panda_joint7: [0.7853981633974483]
- add_weld:
    parent: world
    child: panda::panda_link0
- add_model:
    name: adapter
    file: package://multifingan_sdf/adapter/panda_bh_adapter.sdf
- add_weld:
    parent: panda::panda_link8
    child: adapter::panda_bh_adapter
- add_model:
    name: bh282
    file: package://multifingan_sdf/barrett/bh282_torqueswitch.sdf
- add_weld:
    parent: adapter::bh_mount
    child: bh282::bh_base_link
