"""Decaying contact state reaches subnormal numbers (1e-150 m and below) in settled beds; the
kernels must stay finite there. A bench bed produced NaN at step 19 324 when the kernels were
compiled with reciprocal arithmetic ("arcp"): 0 * (1 / subnormal) = 0 * inf = NaN."""

import math

import numpy as np

from dem.contact.mindlin import mindlin_tangential
from dem.jit import FASTMATH


def test_no_reciprocal_or_approximate_fastmath():
    assert "arcp" not in FASTMATH and "afn" not in FASTMATH and "nnan" not in FASTMATH


def test_mindlin_stays_finite_for_subnormal_history():
    for s0 in (1e-150, 1e-155, 1e-160, 3e-308, 5e-324):
        out = mindlin_tangential(
            -7.5e-155 * s0 / 1e-150, -9.1e-157 * s0 / 1e-150, 0.0, -1.2e-150, -1.5e-152, 0.0,
            0.0, 0.0, 1.0, 5.9e-6, 3.0e7, 1e-5, 1e-4, -0.2275, 0.5, 4.1e-4,
        )
        assert all(math.isfinite(v) for v in out), (s0, out)
    # a displacement below 1e-30 m is dropped; above, it is kept exactly
    out = mindlin_tangential(1e-31, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1e-6, 3e7, 1e-5, 1e-4, -0.2, 0.5, 1.0)
    assert out[3] == 0.0
    out = mindlin_tangential(1e-20, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1e-6, 3e7, 1e-5, 1e-4, -0.2, 0.5, 1.0)
    assert out[3] == 1e-20 and np.isfinite(out[0])
