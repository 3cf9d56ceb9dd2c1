"""Tests of dem.walls.stl: format detection, round trips, scaling and error messages."""

from __future__ import annotations

import logging
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.errors import ConfigError
from dem.walls.stl import read_stl, triangle_normals, write_stl

FUNNEL_SCRIPT = Path(__file__).resolve().parents[2] / "tools" / "liggghts" / "make_funnel_stl.py"


def _mesh(n: int = 5, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(n, 3, 3))


def _ascii(facets: str) -> str:
    return f"solid t\n{facets}endsolid t\n"


GOOD_FACET = (
    " facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n"
    "  endloop\n endfacet\n"
)


def test_ascii_round_trip_exact(tmp_path):
    tri = _mesh()
    p = tmp_path / "a.stl"
    write_stl(p, tri, binary=False, name="box")
    assert p.read_text().startswith("solid box")
    out = read_stl(p)
    assert out.dtype == np.float64 and out.shape == (5, 3, 3)
    np.testing.assert_array_equal(out, tri)


def test_binary_round_trip_float32(tmp_path):
    tri = _mesh(7)
    p = tmp_path / "b.stl"
    write_stl(p, tri, binary=True)
    assert p.stat().st_size == 84 + 50 * 7
    out = read_stl(p)
    np.testing.assert_array_equal(out, tri.astype(np.float32).astype(np.float64))
    # Stored normals are the unit normals of the triangles.
    data = p.read_bytes()
    stored = np.array([struct.unpack_from("<3f", data, 84 + 50 * i) for i in range(7)])
    np.testing.assert_allclose(stored, triangle_normals(tri), atol=1e-6)


def test_binary_with_solid_header_is_binary(tmp_path):
    tri = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0.0, 0, 1], [1, 0, 1], [0, 1, 1]]])
    p = tmp_path / "solidhdr.stl"
    body = b"".join(
        struct.pack("<12fH", 0, 0, 1, *t.reshape(-1).tolist(), 0) for t in tri
    )
    p.write_bytes(b"solid exported by some CAD tool".ljust(80, b" ") + struct.pack("<I", 2) + body)
    np.testing.assert_array_equal(read_stl(p), tri)


def test_scale(tmp_path):
    tri = _mesh(3) * 100.0
    p = tmp_path / "mm.stl"
    write_stl(p, tri, binary=False)
    np.testing.assert_allclose(read_stl(p, scale=0.001), tri * 0.001, rtol=1e-15)


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_scale(tmp_path, scale):
    p = tmp_path / "s.stl"
    write_stl(p, _mesh(1), binary=False)
    with pytest.raises(ConfigError, match="scale"):
        read_stl(p, scale=scale)


def test_case_insensitive_and_whitespace(tmp_path):
    p = tmp_path / "ws.stl"
    p.write_text(
        "SOLID X\r\n\tFACET   NORMAL 0 0 0\r\n OUTER\tLOOP\n\n VERTEX 0 0 0\n Vertex 1e0 0 0\n"
        "vertex 0 1.0E+00 0\n ENDLOOP\nEndFacet\nENDSOLID\n"
    )
    np.testing.assert_array_equal(read_stl(p), [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]])


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match=r"STL file '.*nope\.stl' not found \(resolved to /"):
        read_stl(tmp_path / "nope.stl")


@pytest.mark.parametrize(
    "text, line, fragment",
    [
        (_ascii(GOOD_FACET.replace("vertex 1 0 0", "vertex 1 0")), 5, "3 coordinates"),
        (_ascii(GOOD_FACET.replace("vertex 1 0 0", "vertex 1 abc 0")), 5, "'abc' is not a number"),
        (
            _ascii(GOOD_FACET.replace("   vertex 0 1 0\n", "   vertex 0 1 0\n   vertex 1 1 0\n")),
            7,
            "more than 3 vertices",
        ),
        (_ascii(GOOD_FACET.replace("   vertex 0 1 0\n", "")), 6, "has 2 vertices"),
        (_ascii(GOOD_FACET.replace("outer loop", "outer")), 3, "outer loop"),
        (_ascii(GOOD_FACET + GOOD_FACET.replace("vertex 0 0 0", "vertex nan 0 0")), 11, "finite"),
        ("solid t\n" + GOOD_FACET + " facet normal 0 0 1\n", 9, "ends early"),
    ],
)
def test_malformed_ascii(tmp_path, text, line, fragment):
    p = tmp_path / "bad_ascii.stl"
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        read_stl(p)
    msg = str(exc.value)
    assert "bad_ascii.stl" in msg
    assert f"line {line}" in msg
    assert fragment in msg


def test_truncated_binary(tmp_path):
    p = tmp_path / "trunc.stl"
    write_stl(p, _mesh(4), binary=True)
    p.write_bytes(p.read_bytes()[:-20])
    with pytest.raises(ConfigError) as exc:
        read_stl(p)
    msg = str(exc.value)
    assert "trunc.stl" in msg and "4 triangles" in msg and "284" in msg and "264" in msg


def test_truncated_binary_with_solid_header(tmp_path):
    p = tmp_path / "trunc2.stl"
    write_stl(p, _mesh(2), binary=True)
    data = bytearray(p.read_bytes()[:-1])
    data[:5] = b"solid"
    p.write_bytes(bytes(data))
    with pytest.raises(ConfigError, match="truncated or corrupt binary"):
        read_stl(p)


@pytest.mark.parametrize(
    "payload, fragment",
    [
        (b"", "empty"),
        (b"\x00" * 80 + struct.pack("<I", 0), "zero triangles"),
        (b"solid empty\nendsolid empty\n", "zero triangles"),
        (b"\x01\x02 garbage", "neither ASCII STL"),
    ],
)
def test_empty_and_garbage(tmp_path, payload, fragment):
    p = tmp_path / "e.stl"
    p.write_bytes(payload)
    with pytest.raises(ConfigError, match=fragment) as exc:
        read_stl(p)
    assert "e.stl" in str(exc.value)


def test_nonfinite_binary(tmp_path):
    tri = _mesh(3)
    tri[1, 2, 0] = np.inf
    p = tmp_path / "inf.stl"
    rec = b"".join(struct.pack("<12fH", 0, 0, 0, *t.reshape(-1).tolist(), 0) for t in tri)
    p.write_bytes(b"\x00" * 80 + struct.pack("<I", 3) + rec)
    with pytest.raises(ConfigError, match=r"inf\.stl': triangle 1 has a non-finite"):
        read_stl(p)


def test_degenerate_dropped(tmp_path, caplog):
    good = _mesh(4)
    repeated = np.array([[[0.0, 0, 0], [0, 0, 0], [1, 1, 1]]])
    collinear = np.array([[[0.0, 0, 0], [0.5, 0.5, 0.5], [1, 1, 1]]])
    tri = np.concatenate([good[:2], repeated, good[2:], collinear])
    p = tmp_path / "deg.stl"
    write_stl(p, tri, binary=False)
    with caplog.at_level(logging.WARNING, logger="dem.walls.stl"):
        out = read_stl(p)
    np.testing.assert_array_equal(out, good)
    assert "dropped 2 of 6 degenerate" in caplog.text


def test_all_degenerate_is_error(tmp_path):
    p = tmp_path / "alldeg.stl"
    write_stl(p, np.zeros((2, 3, 3)), binary=True)
    with pytest.raises(ConfigError, match="all 2 triangles are degenerate"):
        read_stl(p)


def test_write_rejects_bad_shape(tmp_path):
    with pytest.raises(ConfigError, match=r"\(n, 3, 3\)"):
        write_stl(tmp_path / "x.stl", np.zeros((2, 3)))


@pytest.mark.skipif(not FUNNEL_SCRIPT.exists(), reason="peer funnel script not available")
def test_liggghts_funnel(tmp_path):
    out = tmp_path / "funnel.stl"
    subprocess.run([sys.executable, str(FUNNEL_SCRIPT), str(out)], check=True, capture_output=True)
    tri = read_stl(out)
    assert tri.shape == (96, 3, 3)
    v = tri.reshape(-1, 3)
    r = np.hypot(v[:, 0], v[:, 1])
    bottom = np.isclose(v[:, 2], 0.10, atol=1e-9)
    top = np.isclose(v[:, 2], 0.16, atol=1e-9)
    assert np.all(bottom | top) and bottom.any() and top.any()
    np.testing.assert_allclose(r[bottom], 0.015, rtol=1e-5)  # '%e' keeps 7 significant digits
    np.testing.assert_allclose(r[top], 0.040, rtol=1e-5)
