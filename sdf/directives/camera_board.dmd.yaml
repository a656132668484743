# RealSense D435 looking at the table from the side at 45 degrees towards (0.55, 0, 0), and the
# ChArUco board lying flat on the table, printed face up (board +z into the table), covering
# x 0.20..0.48 m, y -0.20..0.00 m, in the camera's view. Poses are defaults; scenarios may
# override them.
directives:
- add_model:
    name: d435
    file: package://multifingan_sdf/d435/d435.sdf
- add_weld:
    parent: world
    child: d435::d435_link
    X_PC:
      translation: [0.55, -0.6, 0.6]
      rotation: !Rpy { deg: [0.0, 45.0, 90.0] }
- add_model:
    name: charuco_board
    file: package://multifingan_sdf/charuco_board/charuco_board.sdf
- add_weld:
    parent: world
    child: charuco_board::charuco_board
    X_PC:
      translation: [0.2, 0.0, 0.005]
      rotation: !Rpy { deg: [180.0, 0.0, 0.0] }
