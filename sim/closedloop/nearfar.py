"""Labelled rendered frames for the near/far classifier, and its fit.

Each sample puts the vehicle at a random altitude and ground distance from the pad, facing
it (give or take ``yaw_jitter_rad``), renders the forward camera with the scenario's
realism, runs the real detector on the frame and keeps the detected box's area (image
area fraction, as :class:`~control.signals.Observation` carries it) with the label near
(ground distance ≤ ``near_distance_m``) or far. :func:`fit_from_frames` hands those to
``control.near_far.fit_near_far``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from control.near_far import NearFarModel, fit_near_far
from sim.closedloop.perception import shared_world
from sim.closedloop.scenario import DEFAULT_SCENARIO, ScenarioConfig
from sim.render import FORWARD_MOUNT, Camera, CameraConfig, VehiclePose, render
from vision.detect import PadDetector

__all__ = ["LabelledFrames", "NearFarSampling", "fit_from_frames", "labelled_frames"]


@dataclass(frozen=True)
class NearFarSampling:
    altitude_m: tuple[float, float] = (0.8, 1.7)
    distance_m: tuple[float, float] = (0.5, 8.0)
    near_distance_m: float = 2.0
    yaw_jitter_rad: float = 0.25


@dataclass(frozen=True)
class LabelledFrames:
    areas: npt.NDArray[np.float64]  # detected frames only
    labels: npt.NDArray[np.int64]
    distances_m: npt.NDArray[np.float64]
    rendered: int  # frames rendered (detected or not)


def labelled_frames(
    n: int,
    rng: np.random.Generator,
    sampling: NearFarSampling = NearFarSampling(),
    scenario: ScenarioConfig = DEFAULT_SCENARIO,
) -> LabelledFrames:
    """Render ``n`` forward frames and keep the detected ones, labelled by distance."""
    world = shared_world(scenario)
    camera = Camera(CameraConfig(FORWARD_MOUNT, scenario.realism), rng)
    detector = PadDetector(world.layout, camera.model)
    pn, pe = scenario.pad_center_ne_m
    w, h = camera.model.width_px, camera.model.height_px
    areas, labels, distances = [], [], []
    for i in range(n):
        altitude = float(rng.uniform(*sampling.altitude_m))
        distance = float(rng.uniform(*sampling.distance_m))
        bearing = float(rng.uniform(-math.pi, math.pi))
        north, east = pn + distance * math.cos(bearing), pe + distance * math.sin(bearing)
        yaw = bearing + math.pi + float(rng.uniform(-1.0, 1.0)) * sampling.yaw_jitter_rad
        pose = VehiclePose(north, east, -altitude, yaw_rad=yaw)
        frame = render(camera, pose, world, i / 30.0, rng)
        det = detector.detect(frame.image)
        if det is None:
            continue
        areas.append(det.area_px / (w * h))
        labels.append(int(distance <= sampling.near_distance_m))
        distances.append(distance)
    return LabelledFrames(
        np.array(areas, dtype=np.float64),
        np.array(labels, dtype=np.int64),
        np.array(distances, dtype=np.float64),
        n,
    )


def fit_from_frames(frames: LabelledFrames) -> NearFarModel:
    """``control.near_far.fit_near_far`` on the labelled frames (the default partition)."""
    return fit_near_far(frames.areas, frames.labels)
