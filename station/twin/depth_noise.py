"""Depth noise of the twin's D435: what the rendered (exact) depth image lacks.

Rendered depth is exact to the float; a D435 is not. :class:`DepthNoise` sits between the
``RgbdSensor``'s depth output and the station's ``{camera}.depth_image_32f`` port and adds, per
frame:

- **axial error** with the stereo model of :mod:`cell.d435`, RMS ``z**2 * s / (f * b)``
  (about 2.3 mm at 0.8 m), spatially correlated like a stereo matcher's window (white noise
  blurred by a Gaussian of ``correlation_px`` and rescaled to the stated RMS);
- **no data at depth edges**: a pixel whose neighbour differs by more than ``edge_jump_m`` (an
  occlusion boundary, where the two imagers see different surfaces) reads 0 with probability
  ``edge_dropout``, over a band ``edge_width_px`` wide;
- **random dropouts**: a fraction ``dropout`` of the other pixels reads 0;
- **quantisation** to the Z16 stream's 1 mm step.

0 means no data, as on the device: ``apply_depth_noise`` leaves the renderer's ``inf`` (beyond
``z_far``) and 0 (nearer than ``z_near``) as they are, and the :class:`DepthNoise` system, which
carries every simulated depth port (noise enabled or not), reads both as 0, so the twin's port
follows the one convention of the port contract. The frame's noise is drawn from
``(seed, camera, simulation time in microseconds)``: one frame is the same however often it is
read, two frames at different times differ, and a run repeats for its seed.

Its settings, ``DepthNoiseConfig`` (the scenario's ``depth_noise``), are defined with the other
parts of the scenario in :mod:`station.scenario`."""

import math
import zlib

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F
from scipy import ndimage

from station.scenario import DepthNoiseConfig

__all__ = ["DepthNoise", "apply_depth_noise", "depth_rms_m"]


def depth_rms_m(z: np.ndarray | float, config: DepthNoiseConfig) -> np.ndarray:
    """RMS axial error [m] at depth ``z`` [m]."""
    z = np.asarray(z, dtype=float)
    return z * z * config.subpixel_rms_px / (config.focal_px * config.baseline_m)


def _correlated_normal(shape, sigma_px: float, rng: np.random.Generator) -> np.ndarray:
    """Unit-variance Gaussian noise, correlated over ``sigma_px`` pixels."""
    white = rng.standard_normal(shape)
    if sigma_px <= 0.0:
        return white
    radius = max(1, int(math.ceil(4.0 * sigma_px)))
    x = np.arange(-radius, radius + 1, dtype=float)
    kernel = np.exp(-0.5 * (x / sigma_px) ** 2)
    kernel /= kernel.sum()
    blurred = ndimage.correlate1d(white, kernel, axis=0, mode="reflect")
    blurred = ndimage.correlate1d(blurred, kernel, axis=1, mode="reflect")
    return blurred / float(np.sum(kernel ** 2))  # variance of the separable blur: (sum k^2)^2


def _depth_edges(z: np.ndarray, valid: np.ndarray, jump: float, width: int) -> np.ndarray:
    """Pixels next to a depth jump > ``jump`` (or next to a pixel without depth)."""
    filled = np.where(valid, z, np.inf)
    edges = np.zeros(z.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        dv = ~(np.abs(np.diff(filled, axis=0)) <= jump)
        dh = ~(np.abs(np.diff(filled, axis=1)) <= jump)
    edges[:-1] |= dv
    edges[1:] |= dv
    edges[:, :-1] |= dh
    edges[:, 1:] |= dh
    edges &= valid
    if width > 1:
        edges = ndimage.binary_dilation(edges, iterations=width - 1) & valid
    return edges


def apply_depth_noise(depth: np.ndarray, config: DepthNoiseConfig,
                      rng: np.random.Generator) -> np.ndarray:
    """A noisy copy of an exact H x W depth image [m] (see the module docstring)."""
    z = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(z) & (z > 0.0)
    noisy = z.copy()
    error = _correlated_normal(z.shape, config.correlation_px, rng)
    noisy[valid] += error[valid] * depth_rms_m(z[valid], config)
    if config.quantum_m > 0.0:
        noisy[valid] = np.round(noisy[valid] / config.quantum_m) * config.quantum_m
    drop = np.zeros(z.shape, dtype=bool)
    if config.edge_dropout > 0.0 and config.edge_width_px > 0:
        edges = _depth_edges(z, valid, config.edge_jump_m, config.edge_width_px)
        drop |= edges & (rng.random(z.shape) < config.edge_dropout)
    if config.dropout > 0.0:
        drop |= valid & (rng.random(z.shape) < config.dropout)
    noisy[drop] = 0.0
    noisy[valid & (noisy <= 0.0)] = 0.0
    return noisy.astype(np.float32)


class DepthNoise(LeafSystem):
    """``depth_in`` (exact ``ImageDepth32F``) -> ``depth_out`` (the same with D435 noise when
    the config is enabled), no data (the renderer's inf, NaN) as 0."""

    def __init__(self, camera: str, config: DepthNoiseConfig) -> None:
        super().__init__()
        self._config = config.validate()
        self._camera_key = zlib.crc32(camera.encode())
        self._input = self.DeclareAbstractInputPort(
            "depth_in", AbstractValue.Make(ImageDepth32F()))
        self.DeclareAbstractOutputPort(
            "depth_out", lambda: AbstractValue.Make(ImageDepth32F()), self._calc)

    def _calc(self, context, output) -> None:
        image = self._input.Eval(context)
        stamp = int(round(context.get_time() * 1e6))
        depth = image.data[:, :, 0]
        if self._config.enabled:
            rng = np.random.default_rng([abs(self._config.seed), self._camera_key, stamp])
            noisy = apply_depth_noise(depth, self._config, rng)
        else:
            noisy = np.array(depth, dtype=np.float32)
        noisy[~np.isfinite(noisy)] = 0.0
        out = output.get_mutable_value()
        out.resize(image.width(), image.height())
        out.mutable_data[:, :, 0] = noisy
