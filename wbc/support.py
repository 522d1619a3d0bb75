"""The support polygon: the convex hull of the stance soles' corners, and clipping to it.

The ZMP can only be where the feet push on the floor, and the DCM is held only while the
ZMP can get beyond it.  After a long capture step the feet stand split along a diagonal,
and a box drawn round them covers floor that neither foot touches.  The controller uses
this hull only with ``WBCConfig.support_hull`` on (off: measured worse, docs/wbc.md).
"""

from __future__ import annotations

import numpy as np


def convex_hull(points: np.ndarray) -> list[tuple[float, float]]:
    """The hull's vertices (counter-clockwise, no repeats) of a few 2-D points (rows)."""
    # Plain floats: for the eight corners of two soles, NumPy's per-call cost dominates.
    pts = sorted(map(tuple, np.asarray(points, dtype=float)[:, :2].tolist()))
    if len(pts) <= 2:
        return pts

    def chain(sequence) -> list:
        out: list = []
        for p in sequence:
            while len(out) >= 2:
                (ox, oy), (ax, ay) = out[-2], out[-1]
                if (ax - ox) * (p[1] - oy) - (ay - oy) * (p[0] - ox) > 1e-12:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = chain(pts), chain(reversed(pts))
    return lower[:-1] + upper[:-1]


def clip_to_polygon(points: np.ndarray, hull: list[tuple[float, float]]) -> np.ndarray:
    """Each point (rows) unchanged inside the convex ``hull`` (counter-clockwise vertices),
    else moved to the nearest point of its boundary."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    edges = [(a, b) for a, b in zip(hull, hull[1:] + hull[:1])]
    out = []
    for px, py in points.tolist():
        inside = True
        best, best_d2 = (px, py), float("inf")
        for (ax, ay), (bx, by) in edges:
            ex, ey, rx, ry = bx - ax, by - ay, px - ax, py - ay
            if ex * ry - ey * rx < 0.0:  # right of a counter-clockwise edge: outside
                inside = False
            t = min(1.0, max(0.0, (rx * ex + ry * ey) / max(ex * ex + ey * ey, 1e-18)))
            nx, ny = ax + t * ex, ay + t * ey
            d2 = (nx - px) ** 2 + (ny - py) ** 2
            if d2 < best_d2:
                best, best_d2 = (nx, ny), d2
        out.append((px, py) if inside else best)
    return np.array(out)
