"""The Panda's hardware diagram: Drake's LCM systems for drake-franka-driver's protocol, run
in real time on the wall clock by the arm's command process (``station.hardware.panda_lcm``).

The diagram (:func:`MakePandaLcmDiagram`)::

    LcmInterfaceSystem(lcm_url)
    LcmSubscriberSystem(PANDA_STATUS, lcmt_panda_status, C++ serializer)
        -> PandaStatusReceiver -> panda.position_measured, panda.velocity_estimated,
                                  panda.torque_measured, panda.torque_external
    CheckedStreamPlayer (the checked 1 kHz samples, or the hold; the status watchdog, on the
                         status as decoded on arrival, with its arrival time)
        -> PandaCommandSender(position mode)
        -> LcmPublisherSystem(PANDA_COMMAND, lcmt_panda_command, C++ serializer, 1 kHz)

Its only command input is :class:`CheckedStreamPlayer`'s state: a hold position or the samples
of a trajectory that ``motion`` planned, timed and checked at 1 kHz (the host sends
them; the diagram has no free ``panda.position`` port that could carry an unchecked command).

The clock: ``PandaCommandSender`` stamps each command's ``utime`` with the context's time, and
drake-franka-driver ignores a command more than ``--expire_sec`` from its wall clock
(``cell.panda.PANDA_DRIVER_EXPIRE``). :func:`start_on_wall_clock` therefore starts the context at
the wall-clock time (seconds since the epoch, on a 1 ms tick) and runs the simulator at real-time
rate 1: the context's time is the wall clock, behind it only by however late the process wakes.
A process that falls further behind than ``stall_timeout`` while streaming a motion stops the
motion like any other fault (its commands would be dropped as stale).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from cell.panda import PANDA_JOINTS

__all__ = ["CheckedStreamPlayer", "MakePandaLcmDiagram", "PandaLcmDiagram", "StreamState",
           "start_on_wall_clock", "with_hold", "with_play", "with_replacement"]

_log = logging.getLogger(__name__)
N = len(PANDA_JOINTS)

FRESH_STATUS = 0.01
"""[s] the tracking watchdog reads only a status this fresh (staleness itself is the status
watchdog's)."""


@dataclass(frozen=True)
class StreamState:
    """What the player sends: ``samples[k - start]`` at tick k (clamped to the first and the
    last), ``moving`` while a motion streams."""

    start: int
    samples: np.ndarray
    moving: bool = False


class CheckedStreamPlayer(LeafSystem):
    """Outputs the command of each tick and watches the status (see the module docstring of
    ``station.hardware.panda_lcm`` for the watchdog's rules).

    ``status`` has ``latest`` (the last decoded ``station.hardware.panda_lcm.PandaStatus``, with its
    monotonic arrival time, or None) and ``error`` (why the last message could not be decoded,
    or None); ``on_tick(tick, q)`` is called after each tick's command was published
    (bookkeeping outside the diagram)."""

    def __init__(self, config, status, on_tick=None) -> None:
        super().__init__()
        self._config = config
        self._status, self._on_tick = status, on_tick
        self._state = self.DeclareAbstractState(
            AbstractValue.Make(StreamState(0, np.zeros((1, N)))))
        self.DeclareVectorOutputPort("position", N, self._calc_position,
                                     {self.time_ticket(), self.abstract_state_ticket(self._state)})
        # The watchdog is a publish event, and its verdict an attribute of this system (this
        # player serves one simulator): an unrestricted update would copy the whole stream
        # state, samples and all, every tick. A fault found at tick k holds from tick k or k+1.
        self.fault: str | None = None
        self.fault_time: float | None = None
        self._fault_hold: np.ndarray | None = None
        self.DeclarePeriodicPublishEvent(config.period, 0.0, self._after_tick)

    # -- ticks -------------------------------------------------------------------------------
    def tick(self, t: float) -> int:
        """The tick of context time ``t``: periods since the epoch."""
        return int(round(t / self._config.period))

    @property
    def period(self) -> float:
        return self._config.period

    def stream(self, context) -> StreamState:
        return context.get_abstract_state(self._state).get_value()

    def set_stream(self, context, state: StreamState) -> None:
        context.get_mutable_abstract_state(self._state).set_value(state)

    def _command(self, context) -> np.ndarray:
        if self._fault_hold is not None:
            return self._fault_hold
        s = self.stream(context)
        k = self.tick(context.get_time())
        return s.samples[min(max(k - s.start, 0), len(s.samples) - 1)]

    def _calc_position(self, context, output) -> None:
        output.SetFromVector(self._command(context))

    # -- after each tick: bookkeeping and the watchdog ------------------------------------
    def _after_tick(self, context) -> None:
        if self._on_tick is not None:
            self._on_tick(self.tick(context.get_time()), self._command(context))
        if self.fault is not None:
            return
        s = self.stream(context)
        reason = self._fault_reason(context, s)
        if reason is None:
            return
        status = self._status.latest
        self._fault_hold = status.q.copy() if status is not None else self._command(context)
        self.fault, self.fault_time = reason, time.monotonic()
        _log.error("Panda: %s; holding the last measured position", reason)

    def _fault_reason(self, context, s: StreamState) -> str | None:
        config, status = self._config, self._status.latest
        if self._status.error is not None:
            return f"bad {config.status_channel}: {self._status.error}"
        if status is None:
            return f"no {config.status_channel} received"
        age = time.monotonic() - status.received
        if age > config.status_timeout:
            return (f"{config.status_channel} silent for {age * 1e3:.0f} ms (> "
                    f"{config.status_timeout * 1e3:.0f} ms)")
        if not s.moving:
            return None
        lag = time.time() - context.get_time()
        if lag > config.stall_timeout:
            return (f"the command process fell {lag * 1e3:.0f} ms behind the wall clock (> "
                    f"{config.stall_timeout * 1e3:.0f} ms): its commands would be stale")
        if age <= FRESH_STATUS:
            # The driver's own tracking error: the measured position against the command it
            # was following when it measured (free of the transport's delay).
            # Position and desired position of one message, decoded in Python on arrival.
            tracked = status.q_desired
            if not np.all(np.isfinite(tracked)):
                tracked = self._command(context)
            error = float(np.abs(status.q - tracked).max())
            if error > config.tracking_tolerance:
                return (f"measured position {error:.3f} rad from the command (> "
                        f"{config.tracking_tolerance} rad)")
        return None


@dataclass
class PandaLcmDiagram:
    diagram: object
    lcm: object
    player: CheckedStreamPlayer
    status_subscriber: object


def MakePandaLcmDiagram(config, lcm, status, on_tick=None) -> PandaLcmDiagram:  # noqa: N802
    """The diagram of the module docstring on ``lcm`` (a ``DrakeLcm`` on ``config.lcm_url``),
    its watchdog on ``status`` (see
    :class:`CheckedStreamPlayer`)."""
    from drake import lcmt_panda_command, lcmt_panda_status
    from pydrake.manipulation import PandaCommandSender, PandaControlMode, PandaStatusReceiver
    from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem

    builder = DiagramBuilder()
    builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    subscriber = builder.AddNamedSystem("panda_status_subscriber", LcmSubscriberSystem.Make(
        config.status_channel, lcmt_panda_status, lcm, use_cpp_serializer=True))
    receiver = builder.AddNamedSystem("panda_status_receiver", PandaStatusReceiver(N))
    builder.Connect(subscriber.get_output_port(), receiver.get_input_port())
    player = builder.AddNamedSystem("checked_stream_player",
                                    CheckedStreamPlayer(config, status, on_tick))
    sender = builder.AddNamedSystem(
        "panda_command_sender", PandaCommandSender(N, PandaControlMode.kPosition))
    builder.Connect(player.GetOutputPort("position"), sender.get_input_port())
    publisher = builder.AddNamedSystem("panda_command_publisher", LcmPublisherSystem.Make(
        config.command_channel, lcmt_panda_command, lcm, publish_period=config.period,
        use_cpp_serializer=True))
    builder.Connect(sender.get_output_port(), publisher.get_input_port())
    for name, port in (("position_measured", "position_measured"),
                       ("velocity_estimated", "velocity_measured"),
                       ("torque_measured", "torque_measured"),
                       ("torque_external", "torque_external")):
        builder.ExportOutput(receiver.GetOutputPort(port), f"panda.{name}")
    diagram = builder.Build()
    diagram.set_name("panda_hardware")
    return PandaLcmDiagram(diagram, lcm, player, subscriber)


def start_on_wall_clock(station: PandaLcmDiagram, hold) -> object:
    """A simulator of ``station`` holding ``hold``, paced at real-time rate 1, whose context
    starts now on the wall clock [s since the epoch, on the command period's grid]; initialized
    (the first command is published)."""
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(station.diagram)
    simulator.set_target_realtime_rate(1.0)
    context = simulator.get_mutable_context()
    player_context = station.player.GetMyMutableContextFromRoot(context)
    station.player.set_stream(player_context, StreamState(0, np.asarray(hold, float)[None]))
    period = station.player.period
    context.SetTime(round(time.time() / period) * period)
    simulator.Initialize()
    return simulator


def with_play(state: StreamState, start: int, samples: np.ndarray) -> StreamState:
    return replace(state, start=int(start), samples=np.asarray(samples, float), moving=True)


def with_hold(state: StreamState, q) -> StreamState:
    return replace(state, start=0, samples=np.asarray(q, float).reshape(1, N), moving=False)


def with_replacement(state: StreamState, index: int, samples: np.ndarray,
                     next_tick: int) -> StreamState | None:
    """``state`` with its samples from ``index`` on replaced by ``samples`` (a stop's
    deceleration, planned and checked after the samples before ``index``), or None when that
    is not safe: no motion is streaming, ``index`` is not inside it, or sample ``index`` is due
    before ``next_tick`` (the first tick not yet published: it was sent, or is being sent)."""
    if not state.moving or not 0 < index < len(state.samples) or \
            state.start + index < next_tick:
        return None
    samples = np.asarray(samples, float).reshape(-1, N)
    return replace(state, samples=np.vstack([state.samples[:index], samples]))
