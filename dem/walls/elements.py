"""Flat array layout of wall elements (the geometry the contact kernels see).

A wall (a user-level object with a name, a material and a motion) is made of elements. Every
element is one row of a float64 array ``geo`` of width ``GEO_WIDTH`` plus an integer type code.
All lengths are in m, all directions are unit vectors, all coordinates are in the wall's frame
(local) or in the world frame (current), depending on which array holds them.

Type codes and row layout (columns):

``PLANE``      infinite, one-sided: point p (0:3), unit normal n (3:6). Spheres on the side n points
               to are pushed out; the overlap is ``r - (x - p).n``, so a sphere that sank through is
               still pushed back.
``RECT``       bounded rectangle, two-sided: centre c (0:3), unit normal n (3:6), unit in-plane axis
               u (6:9), half sizes hu (9), hv (10); the second axis is v = n x u.
``DISC``       disc, two-sided: centre c (0:3), unit normal n (3:6), radius (6).
``FRUSTUM``    lateral surface of a truncated cone or cylinder, two-sided: base centre p0 (0:3),
               unit axis a (3:6), length L (6), radius at p0 r0 (7), radius at p0 + L a r1 (8).
``TRIANGLE``   triangle, two-sided: vertices v0 (0:3), v1 (3:6), v2 (6:9).

Points transform with the wall's rigid motion as x' = R x + t; directions as n' = R n; scalars
are unchanged. ``POINT_SLOTS`` and ``DIR_SLOTS`` say which 3-column groups are points and which are
directions for each type, so one kernel can move any element.
"""

from __future__ import annotations

import numpy as np

# kernel constants: compiled code reads the values below (see dem/jit.py, cache key)
GEO_WIDTH = 12

PLANE = 0
RECT = 1
DISC = 2
FRUSTUM = 3
TRIANGLE = 4

TYPE_NAMES = {PLANE: "plane", RECT: "rectangle", DISC: "disc", FRUSTUM: "frustum", TRIANGLE: "triangle"}

# For each type: column offsets of 3-vectors that are points, and of those that are directions.
# Stored as fixed-size int arrays (-1 = unused) so numba kernels can index them.
POINT_SLOTS = np.array(
    [
        [0, -1, -1],  # PLANE
        [0, -1, -1],  # RECT
        [0, -1, -1],  # DISC
        [0, -1, -1],  # FRUSTUM
        [0, 3, 6],  # TRIANGLE
    ],
    dtype=np.int64,
)
DIR_SLOTS = np.array(
    [
        [3, -1, -1],  # PLANE
        [3, 6, -1],  # RECT
        [3, -1, -1],  # DISC
        [3, -1, -1],  # FRUSTUM
        [-1, -1, -1],  # TRIANGLE
    ],
    dtype=np.int64,
)
