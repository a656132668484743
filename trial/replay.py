"""Kinematic replay of a logged trial in Meshcat: the trial's scenario (stored with it) is
rebuilt without cameras and the Panda is put at the commanded positions, frame by frame; the
result is a standalone HTML recording. The hand and the object stay at their initial state (the
log keeps the arm's command stream, not the simulated state)."""

from __future__ import annotations

import logging

import numpy as np

from cell.panda import PANDA_MODEL
from trial.errors import ReplayError

__all__ = ["replay_html"]

LOGGER = logging.getLogger(__name__)


def replay_html(scenario_yaml: str, t: np.ndarray, Q: np.ndarray, fps: float = 30.0,
                meshcat=None) -> str:
    """HTML of a Meshcat recording of the arm following ``Q`` (n x 7 [rad]) at times ``t``
    [s], sampled at ``fps``."""
    from pydrake.common.yaml import yaml_load_typed
    from pydrake.geometry import Meshcat, MeshcatVisualizer

    from station.scenario import Scenario
    from station.twin.builder import MakeStation, station_plant

    if not scenario_yaml:
        raise ReplayError("this trial has no stored scenario (logged before replay existed); "
                          "it cannot be replayed")
    scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml).replace(cameras={})
    meshcat = meshcat or Meshcat()
    station = MakeStation(scenario, meshcat=meshcat)
    plant = station_plant(station)
    panda = plant.GetModelInstanceByName(PANDA_MODEL)
    visualizers = [s for s in station.GetSystems() if isinstance(s, MeshcatVisualizer)]
    context = station.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    for v in visualizers:
        v.StartRecording(set_transforms_while_recording=False)
    times = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    index = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    for time, k in zip(times, index, strict=True):
        context.SetTime(float(time - t[0]))
        plant.SetPositions(plant_context, panda, Q[k])
        station.ForcedPublish(context)
    for v in visualizers:
        v.StopRecording()
        v.PublishRecording()
    LOGGER.info("replayed %d frames over %.1f s", len(times), t[-1] - t[0])
    return meshcat.StaticHtml()
