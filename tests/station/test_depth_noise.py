"""The twin's D435 depth noise: its RMS follows the stereo model, it drops pixels where a D435
has no data, it is quantised to 1 mm, and a frame's noise is a function of seed and time."""

from __future__ import annotations

import numpy as np
import pytest

from cell.d435 import D435_DEPTH_UNIT_M
from station.scenario import DepthNoiseConfig, DepthNoiseConfigError, ScenarioError, load_scenario
from station.twin.depth_noise import apply_depth_noise, depth_rms_m
from station.twin.runner import StationSimulation


def test_rms_follows_the_stereo_model_without_bias():
    config = DepthNoiseConfig(edge_dropout=0.0, dropout=0.0, quantum_m=0.0)
    rng = np.random.default_rng(0)
    for z in (0.5, 0.8, 1.2):
        exact = np.full((480, 640), z)
        errors = apply_depth_noise(exact, config, rng).astype(float) - z
        expected = float(depth_rms_m(z, config))
        assert errors.std() == pytest.approx(expected, rel=0.1)
        assert abs(errors.mean()) < 0.1 * expected
    assert float(depth_rms_m(0.8, config)) == pytest.approx(0.0023, abs=0.0002)  # D435 figure


def test_error_is_spatially_correlated():
    config = DepthNoiseConfig(edge_dropout=0.0, dropout=0.0, quantum_m=0.0)
    errors = apply_depth_noise(np.full((200, 200), 1.0), config,
                               np.random.default_rng(1)) - 1.0
    neighbour = np.corrcoef(errors[:, :-1].ravel(), errors[:, 1:].ravel())[0, 1]
    far = np.corrcoef(errors[:, :-20].ravel(), errors[:, 20:].ravel())[0, 1]
    assert neighbour > 0.5 and abs(far) < 0.05
    white = apply_depth_noise(np.full((200, 200), 1.0),
                              DepthNoiseConfig(correlation_px=0.0, edge_dropout=0.0, dropout=0.0,
                                               quantum_m=0.0), np.random.default_rng(1)) - 1.0
    assert abs(np.corrcoef(white[:, :-1].ravel(), white[:, 1:].ravel())[0, 1]) < 0.05


def test_dropouts_at_depth_edges_quantisation_and_no_data_kept():
    exact = np.full((100, 100), 0.9)
    exact[40:60, 40:60] = 0.8  # a box 10 cm in front of the table
    exact[0, :] = np.inf       # beyond z_far: stays inf
    exact[1, :] = 0.0          # nearer than z_near: stays 0
    config = DepthNoiseConfig(edge_dropout=1.0, dropout=0.0)
    noisy = apply_depth_noise(exact, config, np.random.default_rng(2))
    assert np.all(np.isinf(noisy[0])) and np.all(noisy[1] == 0.0)
    assert np.all(noisy[40, 40:60] == 0.0) and np.all(noisy[39, 41:59] == 0.0)  # both sides
    inner, table = noisy[45:55, 45:55], noisy[10:30, 10:90]
    assert np.all(inner > 0.0) and np.all(table > 0.0)
    steps = noisy[10:30, 10:90] / D435_DEPTH_UNIT_M
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-3)
    rare = apply_depth_noise(np.full((500, 500), 0.9), DepthNoiseConfig(dropout=0.01),
                             np.random.default_rng(3))
    assert 0.007 < np.mean(rare == 0.0) < 0.013


def test_disabled_is_exact_and_bad_settings_are_refused():
    with pytest.raises(DepthNoiseConfigError, match="probability"):
        DepthNoiseConfig(dropout=1.5).validate()
    with pytest.raises(DepthNoiseConfigError, match="baseline_m"):
        DepthNoiseConfig(baseline_m=0.0).validate()
    with pytest.raises(ScenarioError, match="subpixel_rms_px"):
        load_scenario(data="depth_noise: {subpixel_rms_px: -1.0}").validate()


def test_station_depth_is_noisy_per_frame_and_seeded():
    def frames(enabled: bool, seed: int = 0):
        scenario = load_scenario("default")
        scenario.depth_noise = DepthNoiseConfig(enabled=enabled, seed=seed)
        sim = StationSimulation(scenario)
        first = np.array(sim.read("camera0.depth_image_32f").data[:, :, 0])
        again = np.array(sim.read("camera0.depth_image_32f").data[:, :, 0])
        sim.advance(0.1)
        later = np.array(sim.read("camera0.depth_image_32f").data[:, :, 0])
        return first, again, later

    exact, _, _ = frames(False)
    first, again, later = frames(True)
    np.testing.assert_array_equal(first, again)  # one frame, read twice
    assert not np.array_equal(first, later)      # the next frame has new noise
    np.testing.assert_array_equal(first, frames(True)[0])  # same seed: same run
    assert not np.array_equal(first, frames(True, seed=1)[0])
    measured = np.isfinite(exact) & (exact > 0.0) & (first > 0.0)
    errors = first[measured] - exact[measured].astype(float)
    expected = depth_rms_m(exact[measured].astype(float), DepthNoiseConfig())
    assert np.sqrt(np.mean(errors ** 2)) == pytest.approx(np.sqrt(np.mean(expected ** 2)),
                                                          rel=0.15)
    assert 0.001 < np.mean(first[np.isfinite(exact) & (exact > 0.0)] == 0.0) < 0.05


@pytest.mark.parametrize("enabled", [True, False])
def test_the_depth_port_reads_no_data_as_zero(enabled):
    """The system on every simulated depth port: the renderer's inf (nothing within range)
    and NaN come out as 0, the port contract's "no data", with the noise on or off."""
    from pydrake.common.value import AbstractValue
    from pydrake.systems.sensors import ImageDepth32F

    from station.twin.depth_noise import DepthNoise

    image = ImageDepth32F(8, 6)
    image.mutable_data[:, :, 0] = 0.8
    image.mutable_data[0, :, 0] = np.inf
    image.mutable_data[1, 0, 0] = np.nan
    system = DepthNoise("camera0", DepthNoiseConfig(enabled=enabled))
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, AbstractValue.Make(image))
    out = system.get_output_port().Eval(context).data[:, :, 0]
    assert np.all(np.isfinite(out))
    assert np.all(out[0] == 0.0) and out[1, 0] == 0.0
    rest = out[2:]
    if enabled:
        assert np.all((rest == 0.0) | (np.abs(rest - 0.8) < 0.02))
    else:
        assert np.all(rest == np.float32(0.8))
