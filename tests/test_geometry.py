"""Footprint geometry against closed forms and an independent implementation (shapely)."""

import numpy as np
import pytest
import shapely

from lavqa_sumo.risk.geometry import (
    centre_to_front,
    compass_to_heading,
    front_to_centre,
    heading_to_compass,
    rectangle_corners,
    rectangles_distance,
    rectangles_overlap,
)


@pytest.mark.parametrize(
    "angle, heading", [(0, np.pi / 2), (90, 0.0), (180, -np.pi / 2), (270, np.pi), (45, np.pi / 4)]
)
def test_compass_to_heading_known_values(angle, heading):
    got = compass_to_heading(angle)
    assert np.isclose(np.cos(got), np.cos(heading)) and np.isclose(np.sin(got), np.sin(heading))


def test_compass_round_trip():
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 360, 1000)
    assert np.allclose(heading_to_compass(compass_to_heading(a)), a)


def test_front_centre_round_trip_and_offset():
    rng = np.random.default_rng(2)
    x, y, h = rng.normal(size=(3, 100))
    cx, cy = front_to_centre(x, y, h, 4.6)
    assert np.allclose(np.hypot(cx - x, cy - y), 2.3)
    fx, fy = centre_to_front(cx, cy, h, 4.6)
    assert np.allclose(fx, x) and np.allclose(fy, y)
    # heading 0: the centre is behind the bumper along -x
    assert np.allclose(front_to_centre(10.0, 5.0, 0.0, 4.0), (8.0, 5.0))


def test_corners_are_the_rectangle():
    c = rectangle_corners((1.0, 2.0, np.pi / 2), (4.0, 2.0))
    # heading +y: length along y, width along x
    assert np.allclose(sorted(c[:, 0]), [0, 0, 2, 2]) and np.allclose(sorted(c[:, 1]), [0, 0, 4, 4])


def _poly(pose, size):
    return shapely.Polygon(rectangle_corners(pose, size))


def test_overlap_and_distance_match_shapely():
    rng = np.random.default_rng(3)
    n = 3000
    a = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-np.pi, np.pi, n)])
    b = np.column_stack([rng.uniform(-8, 8, n), rng.uniform(-8, 8, n), rng.uniform(-np.pi, np.pi, n)])
    sa = np.column_stack([rng.uniform(3, 12, n), rng.uniform(1.5, 2.6, n)])
    sb = np.column_stack([rng.uniform(3, 12, n), rng.uniform(1.5, 2.6, n)])
    got_overlap = rectangles_overlap(a, sa, b, sb)
    got_dist = rectangles_distance(a, sa, b, sb)
    ref_overlap = np.array([_poly(a[i], sa[i]).intersects(_poly(b[i], sb[i])) for i in range(n)])
    ref_dist = np.array([_poly(a[i], sa[i]).distance(_poly(b[i], sb[i])) for i in range(n)])
    assert 0.2 < ref_overlap.mean() < 0.8  # both cases are well represented
    assert np.array_equal(got_overlap, ref_overlap)
    assert np.allclose(got_dist, ref_dist, atol=1e-9)


def test_touching_counts_as_overlap_and_a_gap_does_not():
    size = (4.0, 2.0)
    assert rectangles_overlap((0, 0, 0), size, (4.0, 0, 0), size)
    assert not rectangles_overlap((0, 0, 0), size, (4.0 + 1e-6, 0, 0), size)
    assert np.isclose(rectangles_distance((0, 0, 0), size, (5.0, 0, 0), size), 1.0)
    # a corner-on-corner gap: distance is the diagonal
    assert np.isclose(rectangles_distance((0, 0, 0), size, (7.0, 6.0, 0), size), np.hypot(3.0, 4.0))


def test_first_corridor_overlap_on_a_straight_lane_in_closed_form():
    from lavqa_sumo.risk.geometry import first_corridor_overlap

    lane = (np.array([[-50.0, 5.0], [0.0, 5.0], [50.0, 5.0]]), 3.0)  # covers 3.5 <= y <= 6.5
    poses = np.column_stack([np.zeros(60), 0.1 * np.arange(60), np.zeros(60)])  # a 4 x 2 m box moving up
    assert first_corridor_overlap(poses, (4.0, 2.0), [lane]) == 25  # its top edge y + 1 reaches 3.5 at y = 2.5
    assert first_corridor_overlap(poses[:25], (4.0, 2.0), [lane]) is None
    assert first_corridor_overlap(poses, (4.0, 2.0), []) is None
