"""Tests of dem.output.vtk: files are parsed back with small independent readers."""

from __future__ import annotations

import base64
import json
import logging
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from core.errors import ConfigError
from dem.output.vtk import write_mesh, write_particles, write_pvd, write_series

# ----------------------------------------------------------------------------------------------
# A minimal legacy-VTK polydata reader (ASCII and BINARY), strict about counts and layout.
# ----------------------------------------------------------------------------------------------


class _Legacy:
    def __init__(self, data: bytes):
        self.d = data
        self.i = 0

    def line(self) -> str:
        j = self.d.index(b"\n", self.i)
        s = self.d[self.i : j].decode("ascii")
        self.i = j + 1
        return s

    def values(self, count: int, kind: str, binary: bool) -> np.ndarray:
        if binary:
            dt = np.dtype(">f4" if kind == "float" else ">i4")
            a = np.frombuffer(self.d, dtype=dt, count=count, offset=self.i)
            self.i += dt.itemsize * count
            if count:
                assert self.d[self.i : self.i + 1] == b"\n", "binary block must end with a newline"
                self.i += 1
            return a.astype(np.float64 if kind == "float" else np.int64)
        out: list[str] = []
        while len(out) < count:
            out += self.line().split()
        assert len(out) == count, "ASCII block has more values than announced"
        return np.array(out, dtype=np.float64 if kind == "float" else np.int64)


def parse_legacy(path) -> dict:
    r = _Legacy(path.read_bytes())
    assert r.line().startswith("# vtk DataFile Version")
    res: dict = {"title": r.line(), "point_data": {}, "cell_data": {}}
    fmt = r.line()
    assert fmt in ("ASCII", "BINARY")
    binary = fmt == "BINARY"
    res["binary"] = binary
    assert r.line() == "DATASET POLYDATA"
    target, count = None, 0
    while r.i < len(r.d):
        tok = r.line().split()
        if not tok:
            continue
        key = tok[0]
        if key == "POINTS":
            n = int(tok[1])
            assert tok[2] == "float"
            res["points"] = r.values(3 * n, "float", binary).reshape(n, 3)
        elif key in ("VERTICES", "POLYGONS"):
            nc, size = int(tok[1]), int(tok[2])
            flat = r.values(size, "int", binary)
            cells, k = [], 0
            for _ in range(nc):
                cells.append(flat[k + 1 : k + 1 + flat[k]].tolist())
                k += flat[k] + 1
            assert k == size
            res[key.lower()] = cells
        elif key in ("POINT_DATA", "CELL_DATA"):
            target, count = res[key.lower()], int(tok[1])
        elif key == "SCALARS":
            name, kind, ncomp = tok[1], tok[2], int(tok[3]) if len(tok) > 3 else 1
            assert r.line() == "LOOKUP_TABLE default"
            a = r.values(count * ncomp, kind, binary)
            target[name] = (kind, a.reshape(count, ncomp) if ncomp > 1 else a)
        elif key == "VECTORS":
            name, kind = tok[1], tok[2]
            target[name] = (kind, r.values(3 * count, kind, binary).reshape(count, 3))
        else:
            raise AssertionError(f"unexpected keyword {key!r}")
    return res


def parse_vtp(path) -> dict:
    root = ET.parse(path).getroot()
    assert root.get("type") == "PolyData" and root.get("byte_order") == "LittleEndian"
    piece = root.find("PolyData/Piece")

    def arr(el):
        dt = np.dtype("<f4" if el.get("type") == "Float32" else "<i4")
        k = int(el.get("NumberOfComponents", "1"))
        if el.get("format") == "ascii":
            a = np.array((el.text or "").split(), dtype=dt)
        else:
            raw = base64.b64decode(el.text or "")
            nbytes = int(np.frombuffer(raw[:4], "<u4")[0])
            assert len(raw) == 4 + nbytes
            a = np.frombuffer(raw[4:], dtype=dt)
        return a.reshape(-1, k) if k > 1 else a

    out = {
        "npts": int(piece.get("NumberOfPoints")),
        "nverts": int(piece.get("NumberOfVerts")),
        "npolys": int(piece.get("NumberOfPolys")),
        "points": arr(piece.find("Points/DataArray")).reshape(-1, 3),
        "point_data": {e.get("Name"): arr(e) for e in piece.findall("PointData/DataArray")},
        "cell_data": {e.get("Name"): arr(e) for e in piece.findall("CellData/DataArray")},
    }
    for tag in ("Verts", "Polys"):
        sec = piece.find(tag)
        if sec is not None:
            out[tag] = {e.get("Name"): arr(e) for e in sec.findall("DataArray")}
    return out


# ----------------------------------------------------------------------------------------------


@pytest.fixture
def particles():
    rng = np.random.default_rng(1)
    n = 6
    return {
        "pos": rng.uniform(-0.1, 0.1, (n, 3)),
        "rad": rng.uniform(0.001, 0.003, n),
        "data": {
            "velocity": rng.normal(size=(n, 3)),
            "id": np.arange(10, 10 + n, dtype=np.int64),
            "speed": rng.uniform(size=n),
            "fixed": np.array([True, False] * 3),
        },
    }


@pytest.mark.parametrize("ascii", [False, True])
def test_particles_legacy_round_trip(tmp_path, particles, ascii):
    p = tmp_path / "particles_0001.vtk"
    write_particles(p, particles["pos"], particles["rad"], particles["data"], ascii=ascii)
    res = parse_legacy(p)
    assert res["binary"] is (not ascii)
    n = len(particles["rad"])
    f32 = lambda a: np.asarray(a, np.float32).astype(np.float64)  # noqa: E731
    np.testing.assert_allclose(res["points"], f32(particles["pos"]), rtol=1e-7)
    assert res["vertices"] == [[i] for i in range(n)]
    pd = res["point_data"]
    assert set(pd) == {"radius", "velocity", "id", "speed", "fixed"}
    assert pd["radius"][0] == "float"
    np.testing.assert_allclose(pd["radius"][1], f32(particles["rad"]), rtol=1e-7)
    assert pd["velocity"][1].shape == (n, 3)
    np.testing.assert_allclose(pd["velocity"][1], f32(particles["data"]["velocity"]), rtol=1e-7)
    assert pd["id"][0] == "int"
    np.testing.assert_array_equal(pd["id"][1], np.arange(10, 10 + n))
    np.testing.assert_array_equal(pd["fixed"][1], [1, 0] * 3)
    np.testing.assert_allclose(pd["speed"][1], f32(particles["data"]["speed"]), rtol=1e-7)


@pytest.mark.parametrize("ascii", [False, True])
def test_zero_particles(tmp_path, ascii):
    p = tmp_path / "empty.vtk"
    write_particles(p, np.zeros((0, 3)), np.zeros(0), {"v": np.zeros((0, 3))}, ascii=ascii)
    res = parse_legacy(p)
    assert res["points"].shape == (0, 3)
    assert res["vertices"] == []
    assert res["point_data"]["radius"][1].shape == (0,)
    assert res["point_data"]["v"][1].shape == (0, 3)


@pytest.mark.parametrize("ascii", [False, True])
def test_mesh_legacy_round_trip(tmp_path, ascii):
    tri = np.random.default_rng(2).uniform(size=(4, 3, 3))
    p = tmp_path / "wall.vtk"
    write_mesh(p, tri, {"element": np.array([0, 0, 1, 2]), "force": np.ones((4, 3))}, ascii=ascii)
    res = parse_legacy(p)
    assert res["points"].shape == (12, 3)
    assert len(res["polygons"]) == 4 and all(len(c) == 3 for c in res["polygons"])
    rebuilt = res["points"][np.array(res["polygons"])]
    np.testing.assert_allclose(rebuilt, tri.astype(np.float32), rtol=1e-7)
    np.testing.assert_array_equal(res["cell_data"]["element"][1], [0, 0, 1, 2])
    np.testing.assert_array_equal(res["cell_data"]["force"][1], np.ones((4, 3)))
    assert res["point_data"] == {}


def test_empty_mesh(tmp_path):
    p = tmp_path / "none.vtk"
    write_mesh(p, np.zeros((0, 3, 3)))
    res = parse_legacy(p)
    assert res["points"].shape == (0, 3) and res["polygons"] == []


@pytest.mark.parametrize("ascii", [False, True])
def test_vtp_particles_and_mesh(tmp_path, particles, ascii):
    p = tmp_path / "p.vtp"
    write_particles(p, particles["pos"], particles["rad"], particles["data"], ascii=ascii)
    res = parse_vtp(p)
    n = len(particles["rad"])
    assert res["npts"] == n and res["nverts"] == n and res["npolys"] == 0
    np.testing.assert_allclose(res["points"], particles["pos"].astype(np.float32), rtol=1e-7)
    np.testing.assert_array_equal(res["Verts"]["connectivity"], np.arange(n))
    np.testing.assert_array_equal(res["Verts"]["offsets"], np.arange(1, n + 1))
    np.testing.assert_allclose(res["point_data"]["radius"], particles["rad"].astype(np.float32))
    np.testing.assert_array_equal(res["point_data"]["id"], particles["data"]["id"])
    assert res["point_data"]["velocity"].shape == (n, 3)

    tri = np.random.default_rng(3).uniform(size=(2, 3, 3))
    m = tmp_path / "m.vtp"
    write_mesh(m, tri, {"k": np.array([5, 7])}, ascii=ascii)
    res = parse_vtp(m)
    assert res["npolys"] == 2 and res["npts"] == 6
    np.testing.assert_array_equal(res["Polys"]["offsets"], [3, 6])
    rebuilt = res["points"][res["Polys"]["connectivity"].reshape(2, 3)]
    np.testing.assert_allclose(rebuilt, tri.astype(np.float32), rtol=1e-7)
    np.testing.assert_array_equal(res["cell_data"]["k"], [5, 7])


def test_pvd_collection(tmp_path, caplog):
    entries = [
        (0.0, "particles_0000.vtp"),
        (0.005, "particles_0001.vtp"),
        (0.005, "wall_0001.vtp", 1),
    ]
    p = tmp_path / "run.pvd"
    with caplog.at_level(logging.WARNING, logger="dem.output.vtk"):
        write_pvd(p, entries)
    assert caplog.text == ""
    root = ET.parse(p).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    ds = root.findall("Collection/DataSet")
    assert [float(d.get("timestep")) for d in ds] == [0.0, 0.005, 0.005]
    assert [d.get("file") for d in ds] == [e[1] for e in entries]
    assert [d.get("part") for d in ds] == ["0", "0", "1"]


def test_pvd_warns_on_legacy_files(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="dem.output.vtk"):
        write_pvd(tmp_path / "a.pvd", [(0.0, "p.vtk")])
    assert "legacy" in caplog.text and "p.vtk" in caplog.text


def test_series_file(tmp_path):
    p = tmp_path / "particles.vtk.series"
    write_series(p, [(0.0, "particles_0000.vtk"), (0.01, "particles_0001.vtk")])
    doc = json.loads(p.read_text())
    assert doc["file-series-version"] == "1.0"
    assert doc["files"] == [
        {"name": "particles_0000.vtk", "time": 0.0},
        {"name": "particles_0001.vtk", "time": 0.01},
    ]
    with pytest.raises(ConfigError, match=".series"):
        write_series(tmp_path / "x.json", [(0.0, "a.vtk")])


def test_bad_inputs(tmp_path):
    pos = np.zeros((3, 3))
    with pytest.raises(ConfigError, match=r"radii must have shape \(3,\)"):
        write_particles(tmp_path / "a.vtk", pos, np.zeros(2))
    with pytest.raises(ConfigError, match="reserved"):
        write_particles(tmp_path / "a.vtk", pos, np.zeros(3), {"radius": np.zeros(3)})
    with pytest.raises(ConfigError, match="no spaces"):
        write_particles(tmp_path / "a.vtk", pos, np.zeros(3), {"my speed": np.zeros(3)})
    with pytest.raises(ConfigError, match=r"'v' must have shape"):
        write_particles(tmp_path / "a.vtk", pos, np.zeros(3), {"v": np.zeros((3, 5))})
    with pytest.raises(ConfigError, match="int32 range"):
        write_particles(tmp_path / "a.vtk", pos, np.zeros(3), {"i": np.array([0, 1, 2**40])})
    with pytest.raises(ConfigError, match="part must be an integer"):
        write_pvd(tmp_path / "a.pvd", [(0.0, "a.vtp", -1)])
