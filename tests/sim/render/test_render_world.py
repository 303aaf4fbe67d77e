"""The world: the floor texture, the box's faces and markers, decals, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.render import (
    DOWNWARD_MOUNT,
    Camera,
    CameraConfig,
    DistractorConfig,
    FloorConfig,
    VehiclePose,
    WorldConfig,
    build_world,
    random_distractors,
    render,
)
from sim.render.textures import mip_chain, periodic_noise
from sim.vehicle import LandingBoxConfig
from vision.detect import PadDetector

SEED = 4


def test_the_same_seed_builds_the_same_floor_and_another_seed_another() -> None:
    a = build_world(WorldConfig(), np.random.default_rng(SEED))
    b = build_world(WorldConfig(), np.random.default_rng(SEED))
    c = build_world(WorldConfig(), np.random.default_rng(SEED + 1))
    assert all(np.array_equal(x, y) for x, y in zip(a.floor.levels, b.floor.levels, strict=True))
    assert not np.array_equal(a.floor.levels[0], c.floor.levels[0])


def test_floor_levels_repeat_seamlessly_and_halve() -> None:
    world = build_world(WorldConfig(floor=FloorConfig(period_px=256)), np.random.default_rng(SEED))
    floor = world.floor
    assert floor.texel_m[1] == pytest.approx(2 * floor.texel_m[0])
    for level, period in zip(floor.levels, floor.period_px, strict=True):
        assert level.shape[0] >= 2 * period and level.shape[0] % period == 0
        assert np.array_equal(level[:period, :period], level[period : 2 * period, :period])
        assert np.array_equal(level[:period, :period], level[:period, period : 2 * period])
    noise = periodic_noise(128, np.random.default_rng(SEED))
    wrap = np.abs(noise[:, 0] - noise[:, -1]).mean()
    step = np.abs(np.diff(noise, axis=1)).mean()
    assert wrap < 2.0 * step  # no seam where the pattern repeats


def test_mip_chain_halves_until_it_is_small() -> None:
    chain = mip_chain(np.zeros((1440, 720, 3), np.uint8))
    assert [lv.shape[:2] for lv in chain][:3] == [(1440, 720), (720, 360), (360, 180)]
    assert min(chain[-1].shape[:2]) >= 16 and not chain[0].flags.writeable


def test_the_box_top_carries_the_pad_and_its_walls_hang_below() -> None:
    box = LandingBoxConfig(center_north_m=1.0, center_east_m=-0.5, height_m=0.3)
    world = build_world(WorldConfig(box=box, box_yaw_rad=0.4), np.random.default_rng(SEED))
    assert world.pad_origin_ned == pytest.approx([1.0, -0.5, -0.3])
    assert world.pad_corners_ned[:, 2] == pytest.approx([-0.3] * 4)
    c, s = math.cos(0.4), math.sin(0.4)
    top_edge = world.pad_corners_ned[1] - world.pad_corners_ned[0]  # art TL -> TR: box east
    assert top_edge / np.linalg.norm(top_edge) == pytest.approx([-s, c, 0.0])
    for marker_id, face in world.fiducial_face.items():
        down = world.fiducial_corners_ned[marker_id][:, 2]
        if face == "top":
            assert down == pytest.approx([-0.3] * 4)
        else:
            assert np.all((down > -0.3) & (down < 0.0)), face
    north_wall = world.fiducial_corners_ned[199].mean(axis=0)  # 199 is on the north wall
    along = north_wall[:2] - world.pad_origin_ned[:2]
    assert along / np.linalg.norm(along) == pytest.approx([c, s])
    assert world.inside_box(np.array([1.0, -0.5, -0.1]))
    assert not world.inside_box(np.array([1.0, -0.5, -0.31]))


def test_world_layout_places_each_fiducial_where_the_world_has_it() -> None:
    world = build_world(WorldConfig(box_yaw_rad=-1.0), np.random.default_rng(SEED))
    for marker_id, corners in world.layout.corners_3d.items():
        assert world.pad_to_ned(corners) == pytest.approx(world.fiducial_corners_ned[marker_id])
    assert world.layout.size_m == 0.5 and world.layout.wall_height_m == pytest.approx(0.3)


def test_a_smaller_pad_sits_centred_on_a_bigger_box() -> None:
    box = LandingBoxConfig(size_north_m=0.8, size_east_m=0.6, height_m=0.4)
    world = build_world(WorldConfig(box=box, pad_size_m=0.5), np.random.default_rng(SEED))
    top = world.box_faces[0]
    assert (top.width_m, top.height_m) == (0.6, 0.8)
    assert world.pad_corners_ned[:, :2].min(axis=0) == pytest.approx([-0.25, -0.25])
    texture = top.levels[0]
    assert texture[texture.shape[0] // 2, 5].mean() > 200  # the bare box top beside the pad
    assert len(world.fiducial_corners_ned) == 7


def test_a_world_without_a_box_has_floor_and_decals_only() -> None:
    decals = (DistractorConfig("marker", 1.0, 1.0), DistractorConfig("checker", -1.0, 0.5))
    world = build_world(WorldConfig(box=None, distractors=decals), np.random.default_rng(SEED))
    assert world.box_faces == () and len(world.decals) == 2
    assert world.fiducial_corners_ned == {}


def test_random_distractors_keep_clear_of_the_box() -> None:
    rng = np.random.default_rng(SEED)
    print(f"seed {SEED}")
    decals = random_distractors(rng, 30, radius_m=3.0, keep_clear_m=1.0)
    assert len(decals) == 30
    assert all(1.0 <= math.hypot(d.north_m, d.east_m) <= 3.0 for d in decals)
    assert len({d.kind for d in decals}) >= 4
    pad_ids = {f.marker_id for f in build_world(WorldConfig(), rng).layout.fiducials}
    assert not pad_ids & {d.marker_id for d in random_distractors(rng, 300)}


def test_decoys_on_the_floor_are_not_taken_for_the_pad() -> None:
    """Foreign markers, black squares and a plain H in view, the box out of it."""
    decals = tuple(
        DistractorConfig(kind, 3.0 + 0.5 * (i // 3), -0.6 + 0.6 * (i % 3), 0.35, 0.3 * i, 100 + i)
        for i, kind in enumerate(("marker", "letter_h", "square", "frame", "checker", "marker"))
    )
    world = build_world(WorldConfig(distractors=decals), np.random.default_rng(SEED))
    camera = Camera(CameraConfig(DOWNWARD_MOUNT), np.random.default_rng(SEED))
    frame = render(camera, VehiclePose(3.3, 0.0, -2.0), world, 0.0, np.random.default_rng(SEED))
    assert frame.image.min() < 40  # the decoys are in view
    assert PadDetector(world.layout, camera.model).detect(frame.image) is None
