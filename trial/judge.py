"""Success judge of a grasp trial, following the paper's protocol: grasp, lift, return to the
start pose, rotate the hand +90 and -90 degrees about joint 7, without dropping the object.

The execution asks the judge to :meth:`Judge.observe` the object after closing the hand (the
grip every slip is measured from) and at the end of each judged phase (:data:`JUDGED_PHASES`);
:meth:`Judge.result` gives the outcome: held through every phase, or the first phase that
failed. At the end of a phase the object counts as held when

- at least ``min_hand_links`` links of the hand touch it (simulated contact results),
- its centre is within ``max_palm_distance`` of the palm frame,
- it sits in the hand as it did after closing: it moved at most ``max_slip_translation`` and
  turned at most ``max_slip_rotation`` relative to the hand,
- it is still above where it started by ``min_rise`` (not lying on the table in the fingers).

:class:`Judge` is the seam; :class:`SimJudge` is the twin's (the only trial code that reads
``sim.*`` ground truth). On hardware, where nothing sees the object: :class:`HandJudge` reads
the hand's joint state (a finger closed well past where it met the object at the grasp means
the object is no longer between the fingers: dropped), and :class:`OperatorJudge` asks the
operator y/n after each phase; the log records which judge gave the verdict.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from cell.barrett import HAND_FRAME, HAND_MODEL
from station.protocols import SimulatedStationRunner
from station.twin.settle import rotation_angle

__all__ = ["GRIP_PHASE", "JUDGED_PHASES", "HandJudge", "HandJudgeConfig", "Judge",
           "JudgeConfig", "JudgeResult", "OperatorJudge", "PhaseVerdict", "SimJudge"]

GRIP_PHASE = "close"
"""The phase after which the grip (the object's pose in the hand) is recorded."""
JUDGED_PHASES = ("lift", "return", "rotate_plus", "rotate_minus")
"""The phases at whose end the object must be held, in protocol order."""


@dataclass(frozen=True)
class JudgeConfig:
    min_hand_links: int = 2
    """Hand links (palm included) that must touch the object."""
    max_palm_distance: float = 0.15
    """[m] object centre to palm frame origin."""
    max_slip_translation: float = 0.03
    """[m] largest move of the object's centre relative to the hand since the grip."""
    max_slip_rotation: float = 0.35
    """[rad] (20 deg) largest turn of the object relative to the hand since the grip."""
    min_rise: float = 0.05
    """[m] the object's centre must stay at least this much above where it started."""


@dataclass(frozen=True)
class PhaseVerdict:
    phase: str
    held: bool
    status: str
    """``held``, ``dropped (<why>)`` or ``slipped (<how much>)``."""
    hand_links: int
    """Hand links touching the object."""
    palm_distance: float | None
    """[m] object centre to palm frame origin (None: a judge that cannot see it)."""
    rise: float | None
    """[m] object centre height above its start (None: a judge that cannot see it)."""
    slip_translation: float | None = None
    """[m] move of the object relative to the hand since the grip (None: no grip recorded)."""
    slip_rotation: float | None = None
    """[rad] turn of the object relative to the hand since the grip."""


@dataclass
class JudgeResult:
    success: bool
    status: str
    """``held``, ``<phase>: dropped (...)`` / ``<phase>: slipped (...)`` of the first failed
    phase, or ``not_judged: <why>``."""
    failed_phase: str | None = None
    phases: dict[str, PhaseVerdict] = field(default_factory=dict)
    """Every observed phase, the grip included."""

    def to_json(self) -> dict:
        """A JSON-able dict (for the trial log)."""
        return {"success": self.success, "status": self.status,
                "failed_phase": self.failed_phase,
                "phases": {k: v.__dict__ for k, v in self.phases.items()}}


@runtime_checkable
class Judge(Protocol):
    """Created before the trial moves anything (it may record the start)."""

    def observe(self, phase: str) -> PhaseVerdict:
        """Look at the object now, at the end of ``phase``."""
        ...

    def result(self) -> JudgeResult:
        """The outcome over the observed phases."""
        ...


class SimJudge:
    """Reads the object's true pose and contacts in the twin. ``object_body``: the object's
    body name (``scenario.object.name``); ``phases``: the phases that must be held (default
    the protocol's)."""

    name = "sim"

    def __init__(self, sim: SimulatedStationRunner, object_body: str,
                 config: JudgeConfig = JudgeConfig(), phases: tuple[str, ...] = JUDGED_PHASES):
        self.sim, self.object_body, self.config, self.required = sim, object_body, config, phases
        self.start = np.array(sim.object_pose().translation())
        self.grip: np.ndarray | None = None
        self.phases: dict[str, PhaseVerdict] = {}

    def observe(self, phase: str) -> PhaseVerdict:
        X_WO = self.sim.object_pose().GetAsMatrix4()
        X_WH = self.sim.frame_pose(HAND_FRAME).GetAsMatrix4()
        X_HO = np.linalg.inv(X_WH) @ X_WO
        touching = self.sim.bodies_in_contact_with(self.object_body)
        links = sum(name.startswith(f"{HAND_MODEL}::") for name in touching)
        distance = float(np.linalg.norm(X_WO[:3, 3] - X_WH[:3, 3]))
        rise = float(X_WO[2, 3] - self.start[2])
        if phase == GRIP_PHASE:
            self.grip = X_HO
        slip_t = slip_r = None
        if self.grip is not None:
            slip_t = float(np.linalg.norm(X_HO[:3, 3] - self.grip[:3, 3]))
            slip_r = rotation_angle(self.grip[:3, :3].T @ X_HO[:3, :3])
        # The grip is where the object starts to be lifted from: no rise is asked of it.
        rise_asked = rise if phase != GRIP_PHASE else np.inf
        verdict = PhaseVerdict(phase, *self._status(links, distance, rise_asked, slip_t, slip_r),
                               links, distance, rise, slip_t, slip_r)
        self.phases[phase] = verdict
        return verdict

    def _status(self, links, distance, rise, slip_t, slip_r) -> tuple[bool, str]:
        c = self.config
        if links < c.min_hand_links:
            return False, f"dropped ({links} hand links touch it, < {c.min_hand_links})"
        if distance > c.max_palm_distance:
            return False, f"dropped ({distance:.3f} m from the palm > {c.max_palm_distance} m)"
        if rise < c.min_rise:
            return False, f"dropped (rose {rise:.3f} m < {c.min_rise} m)"
        if slip_t is not None and slip_t > c.max_slip_translation:
            return False, f"slipped ({slip_t:.3f} m in the hand > {c.max_slip_translation} m)"
        if slip_r is not None and slip_r > c.max_slip_rotation:
            return False, (f"slipped ({np.degrees(slip_r):.1f} deg in the hand > "
                           f"{np.degrees(c.max_slip_rotation):.0f} deg)")
        return True, "held"

    def result(self) -> JudgeResult:
        return _result(self.phases, self.required)


def _result(phases: dict[str, PhaseVerdict], required: tuple[str, ...]) -> JudgeResult:
    out = JudgeResult(False, "", phases=dict(phases))
    if GRIP_PHASE not in phases:
        out.status = "not_judged: the hand did not close on the object"
        return out
    for phase in required:
        verdict = phases.get(phase)
        if verdict is None:
            out.status, out.failed_phase = f"not_judged: {phase} was not reached", phase
            return out
        if not verdict.held:
            out.status, out.failed_phase = f"{phase}: {verdict.status}", phase
            return out
    out.success, out.status = True, "held"
    return out


@dataclass(frozen=True)
class HandJudgeConfig:
    min_fingers: int = 2
    """Fingers that must be stopped on the object (not closed past it)."""
    past_margin: float = 0.2
    """[rad] a finger's proximal angle this far beyond where it met the object at the grasp
    (the evaluation's closed posture of the executed candidate) has closed past the object."""


class HandJudge:
    """The hardware's judge from ``hand.state`` alone (any ``StationRunner``). Before the
    execution the trial tells it where each finger met the object (:meth:`expect`)."""

    name = "hand"

    def __init__(self, runner, config: HandJudgeConfig = HandJudgeConfig(),
                 phases: tuple[str, ...] = JUDGED_PHASES) -> None:
        self.runner, self.config, self.required = runner, config, phases
        self.contact: np.ndarray | None = None
        self.phases: dict[str, PhaseVerdict] = {}

    def expect(self, q_grasp) -> None:
        """``q_grasp``: the executed grasp's closed posture (grasp vector [rad])."""
        self.contact = np.asarray(q_grasp, dtype=float)[1:4]

    def observe(self, phase: str) -> PhaseVerdict:
        q = np.asarray(self.runner.hand_state().grasp_q, dtype=float)[1:4]
        if self.contact is None:
            past = np.zeros(3, dtype=bool)
            status_extra = "no expected finger angles"
        else:
            past = q > self.contact + self.config.past_margin
            status_extra = ""
        on_object = int(np.sum(~past))
        held = on_object >= self.config.min_fingers
        if held:
            status = "held"
        else:
            status = (f"dropped ({int(past.sum())} fingers closed past the object: "
                      f"{np.round(q, 2).tolist()} rad against {np.round(self.contact, 2).tolist()} "
                      f"+ {self.config.past_margin})")
        if status_extra:
            status += f" ({status_extra})"
        verdict = PhaseVerdict(phase, held, status, on_object, None, None)
        self.phases[phase] = verdict
        return verdict

    def result(self) -> JudgeResult:
        return _result(self.phases, self.required)


class OperatorJudge:
    """Asks the operator, after the grip and each judged phase, whether the object is held
    (``ask``: a function of the question returning the answer; default the terminal)."""

    name = "operator"

    def __init__(self, ask=input, phases: tuple[str, ...] = JUDGED_PHASES) -> None:
        self.ask, self.required = ask, phases
        self.phases: dict[str, PhaseVerdict] = {}

    def observe(self, phase: str) -> PhaseVerdict:
        while True:
            answer = str(self.ask(f"after {phase}: is the object held in the hand? [y/n] "))
            answer = answer.strip().lower()
            if answer in ("y", "yes", "n", "no"):
                break
        held = answer.startswith("y")
        verdict = PhaseVerdict(phase, held, "held" if held else "dropped (the operator)",
                               0, None, None)
        self.phases[phase] = verdict
        return verdict

    def result(self) -> JudgeResult:
        return _result(self.phases, self.required)

