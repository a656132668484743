"""The real cell's hardware path (``docs/hardware.md``): ``station.hardware.connect`` connects it
as a ``StationRunner`` (``station.hardware.runner.HardwareStationRunner``): the Panda over LCM
(``panda_lcm``, its Drake diagram in a real-time sender process: ``panda_lcm_diagram``,
``realtime``), the BH8-282 over CAN (``barrett_can``), the older BH8-262 over its serial line
(``barrett_serial``) and the RealSense as ports (``camera`` over ``realsense_device``, with the
configuration in ``realsense_config``; ``realsense`` the same as a Drake system).

It imports the station's shared modules, never the twin (``station.twin``). Importing this
package imports nothing: ``lcm``, ``python-can``, ``pyserial`` and ``pyrealsense2`` are imported
by the modules that need them.
"""
