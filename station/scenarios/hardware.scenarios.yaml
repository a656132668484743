# Named scenarios of the hardware station (station.hardware): the cell's default geometry, with
# the buses of the real drivers. A map given here replaces the default map, so both drivers are
# listed.

# A dry run on this machine: drake-franka-driver stood in by apps/panda_lcm_sim.py on LCM over
# loopback multicast, the BH8-282's pucks by apps/barrett_can_sim.py on python-can's
# udp_multicast bus (both work across processes, neither leaves the host: ttl=0).
hardware_dryrun:
  lcm_buses:
    default:
      lcm_url: "udpm://239.255.76.67:7667?ttl=0"
  model_drivers:
    panda: !PandaDriver {}
    bh282: !BarrettHandDriver
      can_interface: udp_multicast
      can_channel: 239.74.163.2

# The lab's cell: drake-franka-driver on the host's LCM (default multicast URL), the hand on
# SocketCAN can0 at 1 Mbit/s (set with `ip link set can0 type can bitrate 1000000`), the only
# connected D435 as camera0 (give its serial to pick one: realsense: {camera0: {serial: "..."}}).
hardware:
  lcm_buses:
    default:
      lcm_url: "udpm://239.255.76.67:7667?ttl=1"
  model_drivers:
    panda: !PandaDriver {}
    bh282: !BarrettHandDriver
      can_interface: socketcan
      can_channel: can0
