"""The support polygon: the soles' convex hull and clipping points (ZMP, DCM) to it."""

import numpy as np
import pytest

from wbc.support import clip_to_polygon, convex_hull


def sole(x: float, y: float) -> np.ndarray:
    """A 0.2 × 0.1 m sole's corners with its rear inner corner at (x, y)."""
    return np.array([[x, y], [x + 0.2, y], [x + 0.2, y + 0.1], [x, y + 0.1]])


def test_the_hull_keeps_the_outer_corners_counter_clockwise_and_drops_inner_points():
    hull = convex_hull(np.vstack([sole(0.0, 0.0), [[0.1, 0.05]]]))
    assert hull == [(0.0, 0.0), (0.2, 0.0), (0.2, 0.1), (0.0, 0.1)]


def test_points_inside_stay_and_points_outside_go_to_the_nearest_edge_or_corner():
    hull = convex_hull(sole(0.0, 0.0))
    clipped = clip_to_polygon(np.array([[0.1, 0.05], [0.5, 0.05], [0.5, 0.5]]), hull)
    assert clipped[0] == pytest.approx([0.1, 0.05])
    assert clipped[1] == pytest.approx([0.2, 0.05])
    assert clipped[2] == pytest.approx([0.2, 0.1])


def test_feet_split_along_a_diagonal_do_not_support_the_corner_of_their_bounding_box():
    # After a long capture step: one foot 0.4 m ahead of and 0.3 m beside the other.  The
    # corner of the box round them is far from either sole; the hull's edge is nearer.
    hull = convex_hull(np.vstack([sole(0.0, 0.0), sole(0.4, -0.3)]))
    corner = np.array([[0.0, -0.3]])
    clipped = clip_to_polygon(corner, hull)[0]
    assert np.linalg.norm(clipped - corner[0]) > 0.15
    # ... and it lies on the segment joining the soles' outer corners (0, 0) and (0.4, -0.3).
    assert clipped[1] == pytest.approx(-0.75 * clipped[0])
