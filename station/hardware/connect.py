"""Connecting the real cell (or its stand-ins) as a ``StationRunner``: the Panda over LCM
(``station.hardware.panda_lcm``) on the scenario's ``lcm_buses`` URL and ``PandaDriver`` channels,
the BH8-282 over CAN (``station.hardware.barrett_can``) on its ``BarrettHandDriver`` bus, or the
older BH8-262 over its serial line (``station.hardware.barrett_serial``) when the driver names a
``serial_port``.

Why a runner and not a diagram returned by ``MakeStation(hardware=True)``: the arm needs a
command every 1 ms while the host computes for seconds (perception, grasp sampling, planning in
Python, which holds its interpreter's lock for tens of ms: a thread gave 32 ms gaps, measured).
So the Panda's Drake diagram (``station.hardware.panda_lcm_diagram``: ``LcmInterfaceSystem``,
``PandaStatusReceiver``, ``PandaCommandSender`` on the scenario's bus) runs in real time on the
wall clock in a process of its own, and the host reaches it through this runner, which is the
``StationRunner`` the twin's code already drives. The RealSense's ports come from
``station.hardware.camera`` (a device or a recording).
"""

from __future__ import annotations

import logging
import time

from station.drivers_config import BarrettHandDriver, PandaDriver
from station.errors import StationError
from station.hardware.barrett_can import BarrettCanConfig, BarrettCanHand
from station.hardware.panda_lcm import PandaLcmArm, PandaLcmConfig
from station.hardware.realsense_config import RealSenseConfig
from station.hardware.runner import HardwareStationRunner

__all__ = ["CameraStation", "HardwareConfigError", "connect_hardware", "lcm_url_of",
           "realsense_of"]

_log = logging.getLogger(__name__)


class HardwareConfigError(StationError):
    """The scenario cannot drive hardware as it is (e.g. an in-process LCM URL)."""


def _driver(scenario, kind):
    found = [d for d in scenario.model_drivers.values() if isinstance(d, kind)]
    if len(found) != 1:
        raise HardwareConfigError(f"the scenario needs one {kind.__name__}, has {len(found)}")
    return found[0]


def lcm_url_of(scenario, lcm_url: str | None = None) -> str:
    """The Panda's LCM URL: ``lcm_url`` if given, else its ``PandaDriver.lcm_bus`` in the
    scenario's ``lcm_buses``; an in-process (``memq://``) URL is refused."""
    panda = _driver(scenario, PandaDriver)
    if lcm_url is None:
        if panda.lcm_bus not in scenario.lcm_buses:
            raise HardwareConfigError(f"PandaDriver.lcm_bus {panda.lcm_bus!r} is not in the "
                                      f"scenario's lcm_buses ({', '.join(scenario.lcm_buses)})")
        lcm_url = scenario.lcm_buses[panda.lcm_bus].lcm_url
    if lcm_url.startswith("memq://"):
        raise HardwareConfigError(
            f"LCM URL {lcm_url} is in-process only; give the driver's (--lcm-url "
            "udpm://239.255.76.67:7667?ttl=0) or a hardware scenario (hardware, "
            "hardware_dryrun)")
    return lcm_url


def realsense_of(scenario, camera: str = "camera0", serial: str | None = None,
                 recording: str | None = None) -> RealSenseConfig:
    """The RealSense of ``camera``: ``serial`` / ``recording`` if given, else the scenario's
    ``realsense`` entry, else the only connected device."""
    chosen = scenario.realsense.get(camera)
    return RealSenseConfig(name=camera, serial=serial or (chosen.serial if chosen else None),
                           recording=str(recording) if recording is not None
                           else (chosen.recording if chosen else None))


class CameraStation:
    """The camera alone as a station (reads and waits), for what needs no arm: the board
    extrinsics of ``calibration.run_board_extrinsics``."""

    def __init__(self, scenario, camera: RealSenseConfig) -> None:
        from station.camera_pose import scenario_camera_pose
        from station.hardware.camera import HardwareCamera

        self.camera = HardwareCamera(camera, scenario_camera_pose(scenario, camera.name))
        self._start = time.monotonic()

    @property
    def time(self) -> float:
        return time.monotonic() - self._start

    def advance(self, duration: float) -> None:
        time.sleep(max(0.0, duration))

    def read(self, port_name: str):
        if not port_name.startswith(f"{self.camera.name}."):
            raise HardwareConfigError(f"{port_name}: only the camera is connected")
        return self.camera.read(port_name)

    def close(self) -> None:
        self.camera.close()


def _hand_driver(driver: BarrettHandDriver):
    """The BH8-262 over its serial line when the driver names a ``serial_port``, else the
    BH8-282 over CAN."""
    if driver.serial_port:
        from station.hardware.barrett_serial import BarrettSerialConfig, BarrettSerialHand
        return BarrettSerialHand(BarrettSerialConfig(driver.serial_port, driver.serial_baud,
                                                     timeout=max(driver.can_timeout, 1.0)))
    return BarrettCanHand(BarrettCanConfig(driver.can_interface, driver.can_channel,
                                           driver.can_bitrate or None, driver.can_timeout))


def connect_hardware(scenario, lcm_url: str | None = None, hand: bool = True,
                     camera: RealSenseConfig | None = None) -> HardwareStationRunner:
    """Start the Panda's command process (it holds the measured position), with ``hand`` wake
    the BH8-282, with ``camera`` open the RealSense (a device or a recording; its pose from the
    scenario's camera of that name); the runner, to ``close()`` when done. Typed errors when a
    driver does not answer; nothing moves before then."""
    panda = _driver(scenario, PandaDriver)
    url = lcm_url_of(scenario, lcm_url)
    arm = PandaLcmArm(PandaLcmConfig(url, panda.command_channel, panda.status_channel))
    arm.start()
    barrett = None
    if hand:
        driver = _driver(scenario, BarrettHandDriver)
        try:
            barrett = _hand_driver(driver)
            barrett.wake()
        except Exception:
            arm.stop()
            if barrett is not None:
                barrett.close()
            raise
    realsense = None
    if camera is not None:
        from station.camera_pose import scenario_camera_pose
        from station.hardware.camera import HardwareCamera
        try:
            realsense = HardwareCamera(camera, scenario_camera_pose(scenario, camera.name))
        except Exception:
            arm.stop()
            if barrett is not None:
                barrett.close()
            raise
    _log.info("hardware station: Panda on %s%s%s", url,
              "" if barrett is None else ", BH8-282 awake",
              "" if realsense is None else f", {camera.name} open")
    return HardwareStationRunner(arm, barrett, realsense)
