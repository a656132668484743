"""Stand-ins for the cell's drivers, for tests and dry runs without the cell: programs that play
the other end of a ``station.hardware`` driver over the same protocol (run as processes by
``apps/panda_lcm_sim.py``, ``apps/barrett_can_sim.py``, ``apps/barrett_serial_sim.py``): the
Panda's LCM driver with a kinematic arm (``panda_lcm_peer``), the BH8-282's CAN pucks
(``barrett_can_peer``), the BH8-262 on a pseudo-terminal (``barrett_serial_peer``); and RealSense
recordings written from arrays (``realsense_recording``: the twin's view as a ``.db3``,
``apps/record_twin_view.py``).

They import the hardware drivers' codecs (``station.hardware``), which they mirror; nothing of
the station imports them.
"""
