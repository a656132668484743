"""Addresses for tests whose peers talk over UDP multicast on this machine: ports the kernel
hands out as free, so concurrent test runs (two CI jobs, a developer's second shell) do not
share a bus, as they could with addresses derived from the process id."""

from __future__ import annotations

import socket


def free_udp_port() -> int:
    """A UDP port no socket on this machine is bound to now (the kernel's pick)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        return int(s.getsockname()[1])


def lcm_url() -> str:
    """An LCM multicast URL on a free port, not looped off this machine (ttl 0)."""
    return f"udpm://239.255.76.67:{free_udp_port()}?ttl=0"


def multicast_group(first: int) -> str:
    """A multicast group 239.<first>.x.y with x.y from a free port (CAN over UDP multicast
    uses one fixed port, so its buses differ by group)."""
    port = free_udp_port()
    return f"239.{first}.{port >> 8}.{port & 255}"
