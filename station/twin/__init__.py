"""The simulated twin: the cell's Drake diagram built from a ``Scenario``
(``station.twin.builder.MakeStation``: the plant with its contact properties (``contact``), the
simulated Panda joint impedance (``panda_sim``) and BH8-282 TorqueSwitch (``hand_sim``) drivers,
the D435 cameras (``cameras``) with their depth noise (``depth_noise``)), and its runner
(``station.twin.runner.StationSimulation``, a ``SimulatedStationRunner``) that frees the diagram
when closed (``lifetime``).

It imports the station's shared modules (``station.ports``, ``station.scenario``, ...), never the
cell's hardware (``station.hardware``). Importing this package imports nothing; its modules
import pydrake.
"""
