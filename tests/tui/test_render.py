"""The half-block drawing: canvas output, viewport mapping, grasp arrows, the zoomed crop and which
arrow a click lands on."""

from __future__ import annotations

import numpy as np
import pytest

from plugins.segment_oracle import OracleSegmenter
from tests.tui import doubles
from tui.render.canvas import UPPER_HALF, Canvas
from tui.render.scene import (BEST_COLOUR, CURRENT_COLOUR, GRIPPER_COLOUR, Viewport, grasp_arrow_px, grasp_canvas,
                              grasp_crop, grasp_near, grasp_viewport, pixel_point_m, scene_canvas,
                              segment_pixel_box)


@pytest.fixture(scope="module")
def scene():
    cloud = doubles.render(doubles.default_objects(None), doubles.camera())
    segmentation = OracleSegmenter().segment(cloud)
    grasps = doubles.FaceSampler().sample(cloud, segmentation, segmentation.segments[0], None)
    return cloud, segmentation, grasps


def test_a_cell_shows_two_pixels():
    canvas = Canvas.blank(2, 1)
    canvas.pixels[0, 0] = (255, 0, 0)  # top of cell 0
    canvas.pixels[1, 0] = (0, 0, 255)  # bottom of cell 0
    (segments,) = canvas.lines()
    first = segments[0]
    assert first.text[0] == UPPER_HALF
    assert first.style.color.triplet == (255, 0, 0) and first.style.bgcolor.triplet == (0, 0, 255)


@pytest.mark.parametrize("crop, size, uv", [
    ((0, 0, 128, 96), (100, 60), (64.0, 48.0)),   # whole image, letterboxed sideways
    ((40, 30, 80, 60), (80, 80), (50.0, 35.0)),   # a zoomed crop
])
def test_viewport_round_trip(crop, size, uv):
    view = Viewport.fit(crop, *size)
    xy = view.to_canvas(uv)[0]
    assert view.to_camera(xy) == pytest.approx(uv)


def test_scene_numbers_each_object(scene):
    cloud, segmentation, _ = scene
    canvas, _ = scene_canvas(cloud, segmentation, 64, 24, selected=1)
    texts = {lab.text for lab in canvas.labels}
    assert texts == {"[1]", "2"}, "the picked object's number is bracketed"


def test_grasp_crop_holds_the_object_and_arrows(scene):
    cloud, segmentation, grasps = scene
    seg = segmentation.segments[0]
    u0, v0, u1, v1 = grasp_crop(cloud, seg, grasps, aspect=1.5)
    b = segment_pixel_box(seg, cloud.shape[1])
    assert u0 <= b[0] and v0 <= b[1] and u1 >= b[2] and v1 >= b[3]
    assert (u1 - u0) / (v1 - v0) == pytest.approx(1.5)


def test_grasp_canvas_colours(scene):
    cloud, segmentation, grasps = scene
    canvas = grasp_canvas(cloud, segmentation, segmentation.segments[0], grasps, current=2, cols=60, rows=30)
    colours = {tuple(p) for p in canvas.pixels.reshape(-1, 3)}
    assert {BEST_COLOUR, CURRENT_COLOUR, GRIPPER_COLOUR} <= colours, "best, highlighted and the gripper are drawn"
    assert any(lab.text.strip() == "3" for lab in canvas.labels), "the highlighted candidate is numbered"


def test_arrow_head_is_the_grasped_point(scene):
    cloud, _, grasps = scene
    view = Viewport(0, 0, 1.0)
    tail, head = grasp_arrow_px(cloud, view, grasps[0])
    assert head == pytest.approx(cloud.camera.project(grasps[0].position_m[None])[0])
    assert np.linalg.norm(tail - head) > 1, "the shaft has a length"


@pytest.mark.parametrize("cell, max_cells, expected", [
    ((58, 22), 3.0, 3),     # on the middle of candidate 3's shaft (horizontal, x 43 to 74, y 22.9 cells)
    ((58, 25), 3.0, 3),     # 2.4 cells below it: still within reach
    ((58, 27), 3.0, None),  # 4.4 cells below it: out of reach
    ((58, 27), 5.0, 3),     # ... unless the reach is larger
    ((27, 22), 3.0, 4),     # on candidate 4's shaft, which points the other way from the same head
    ((80, 0), 3.0, None),   # a corner, far from every arrow
])
def test_the_arrow_nearest_a_click(scene, cell, max_cells, expected):
    cloud, segmentation, grasps = scene
    view = grasp_viewport(cloud, segmentation.segments[0], grasps, 86, 88)
    got = grasp_near(cloud, view, grasps, cell, max_cells)
    assert got == expected, f"cell {cell} within {max_cells} cells: expected candidate {expected}, got {got}"


def test_pixel_point_on_the_table(scene):
    cloud, _, _ = scene
    point = pixel_point_m(cloud, (64, 80))
    assert point[2] == pytest.approx(doubles.TABLE_Z_M, abs=1e-3)
    assert pixel_point_m(cloud, (64, 1)) is None, "nothing but floor-less background up there"
