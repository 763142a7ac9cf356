"""HeadCamera: aiming by computation, an organised cloud in the base frame, labels from the mask."""

from __future__ import annotations

import time

import numpy as np
import pytest

from sim.camera import DepthNoise, HeadCamera
from sim.world import SimWorld

pytestmark = pytest.mark.sim

TABLE_TOP_M = 0.73
BOX_XY_M = (0.70, -0.05)
BOX_HEIGHT_M = 0.12


@pytest.fixture(scope="module")
def scene():
    with SimWorld() as w:
        w.add_table(size_m=(0.6, 1.0), height_m=TABLE_TOP_M, centre_m=(0.75, 0.0))
        w.add_object("box", "box", BOX_XY_M, yaw_rad=0.3)
        w.add_object("can", "can", (0.65, 0.25))
        w.settle(0.2)
        cam = HeadCamera(w)
        start = time.perf_counter()
        cloud = cam.look(np.array([0.75, 0.0, TABLE_TOP_M]))
        print(f"\nlook (point + render + cloud): {time.perf_counter() - start:.3f} s "
              f"(render {cloud.meta['render_s']:.3f} s)")
        yield w, cam, cloud


def test_cloud_is_organised(scene):
    _, _, cloud = scene
    assert cloud.xyz_m.shape == (480, 640, 3) and cloud.xyz_m.dtype == np.float32
    assert cloud.rgb.shape == (480, 640, 3) and cloud.rgb.dtype == np.uint8
    assert cloud.labels.shape == (480, 640)
    assert cloud.frame == "base_link"


def test_aim_puts_target_on_optical_axis(scene):
    world, cam, _ = scene
    # aim at an empty spot on the table; the image centre must see that spot
    target = np.array([0.85, -0.3, TABLE_TOP_M])
    cloud = cam.look(target)
    centre = cloud.xyz_m[239:241, 319:321].reshape(-1, 3).mean(axis=0)
    assert centre == pytest.approx(target, abs=0.01), "the image centre sees the target"
    cam.look(np.array([0.75, 0.0, TABLE_TOP_M]))


def test_box_points_at_true_position(scene):
    _, _, cloud = scene
    box = cloud.xyz_m[cloud.labels == 20]
    assert len(box) > 1000, "the box is seen"
    top = box[box[:, 2] > TABLE_TOP_M + BOX_HEIGHT_M - 0.003]
    assert top[:, :2].mean(axis=0) == pytest.approx(BOX_XY_M, abs=0.01), "the box top is centred on the box"
    assert box[:, 2].max() == pytest.approx(TABLE_TOP_M + BOX_HEIGHT_M, abs=0.005)
    table = cloud.xyz_m[cloud.labels == 1]
    top_surface = table[np.abs(table[:, 2] - TABLE_TOP_M) < 0.01]
    assert len(top_surface) > 0.9 * np.count_nonzero(table[:, 2] > 0.7), "table points lie on its top"


def test_labels_follow_scene_order_and_project_back(scene):
    world, _, cloud = scene
    # (object, expected label): 10 * (index + 1) for the index-th object, 1-based
    for name, label in (("box", 20), ("can", 30)):
        assert world.object(name).label == label
        centre = np.array([*(BOX_XY_M if name == "box" else (0.65, 0.25)), TABLE_TOP_M + 0.11])
        u, v = cloud.camera.project(centre[None])[0]
        assert cloud.labels[int(round(v)), int(round(u))] == label, f"{name}'s top projects onto its label"
    assert set(np.unique(cloud.labels)) == {0, 1, 20, 30}


def test_invalid_points_are_nan_and_unlabelled(scene):
    world, _, _ = scene
    cam = HeadCamera(world, far_m=1.2)
    cloud = cam.capture()
    invalid = ~np.isfinite(cloud.xyz_m).all(axis=-1)
    assert invalid.any(), "the floor beyond 1.2 m is out of range"
    assert (cloud.labels[invalid] == 0).all()


def test_depth_noise_is_reproducible(scene):
    world, _, clean = scene
    a = HeadCamera(world, noise=DepthNoise(seed=3)).capture()
    b = HeadCamera(world, noise=DepthNoise(seed=3)).capture()
    np.testing.assert_array_equal(a.xyz_m, b.xyz_m)
    err = np.nanmedian(np.linalg.norm(a.xyz_m - clean.xyz_m, axis=-1))
    assert 0.0002 < err < 0.01, f"noise of a few millimetres, got {err:.4f} m"
