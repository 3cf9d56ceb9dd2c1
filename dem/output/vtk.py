"""VTK files for ParaView, written without any external dependency.

Two polydata writers, :func:`write_particles` (one vertex cell per sphere, with a ``radius`` point
array for the Glyph filter: Glyph type Sphere, Scale Array ``radius``, Scale Factor 2) and
:func:`write_mesh` (triangles, e.g. walls from :mod:`dem.walls.tessellate` or an STL tool). The
file format follows the extension of ``path``:

``.vtk``  legacy VTK (version 3.0), BINARY (big-endian float32 / int32, as the legacy format
          requires) or ASCII with ``ascii=True`` (for debugging).
``.vtp``  VTK XML PolyData, base64 inline binary (little-endian) or ASCII with ``ascii=True``.

Time series: :func:`write_pvd` writes a ParaView collection (``.pvd``). ParaView's PVD reader
only opens the VTK *XML* formats (.vtp, .vtu, ...), not legacy ``.vtk`` files, so write ``.vtp``
files for a ``.pvd``; for legacy files use :func:`write_series`, which writes a ParaView
``.vtk.series`` JSON file (ParaView >= 5.5) that works with any reader. Both open in one click.

Floating-point data are stored as float32, integer and boolean data as int32.
"""

from __future__ import annotations

import base64
import json
import logging
import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from core.errors import ConfigError

__all__ = ["write_particles", "write_mesh", "write_pvd", "write_series"]

log = logging.getLogger(__name__)

_XML_EXTENSIONS = {".vtp", ".vtu", ".vti", ".vtr", ".vts", ".vtm", ".pvtp", ".pvtu"}
_NAME_RE = re.compile(r"[A-Za-z0-9_.:+\-\[\]()]+")
_INT32 = np.iinfo(np.int32)


# ----------------------------------------------------------------------------------------------
# Public writers
# ----------------------------------------------------------------------------------------------


def write_particles(
    path: str | os.PathLike,
    positions: np.ndarray,
    radii: np.ndarray,
    point_data: Mapping[str, np.ndarray] | None = None,
    ascii: bool = False,
    title: str = "surrogate-cal particles",
) -> None:
    """Write spheres as a polydata point cloud (one VERTEX cell per particle).

    Parameters
    ----------
    path : str or os.PathLike
        Output file, ``.vtk`` (legacy) or ``.vtp`` (XML); missing folders are created.
    positions : np.ndarray, shape (n, 3)
        Sphere centres (m). n = 0 writes a valid empty file.
    radii : np.ndarray, shape (n,)
        Sphere radii (m), written as the point array ``radius``.
    point_data : dict of str to np.ndarray, optional
        Extra per-particle arrays: shape (n,) -> scalars, (n, 3) -> vectors, (n, k) with k = 2 or 4
        -> k-component scalars. Float dtypes are written as float32, integer and bool as int32.
        Names must be non-empty without spaces and must not be ``radius``.
    ascii : bool
        Write text instead of binary (larger and slower; for debugging).
    title : str
        Legacy header title (one line, up to 255 characters).
    """
    fname = os.fspath(path)
    pos = _as_points(positions, fname, "positions")
    n = pos.shape[0]
    rad = np.asarray(radii)
    if rad.shape != (n,):
        raise ConfigError(
            f"VTK file '{fname}': radii must have shape ({n},) to match positions, got {rad.shape}"
        )
    data = {"radius": rad}
    for key, val in (point_data or {}).items():
        if key == "radius":
            raise ConfigError(
                f"VTK file '{fname}': point_data key 'radius' is reserved (radii are written as "
                f"'radius' already); rename the array"
            )
        data[key] = val
    arrays = _prepare_arrays(data, n, fname, "point_data")
    conn = np.arange(n, dtype=np.int64)
    offsets = np.arange(1, n + 1, dtype=np.int64)
    _write_polydata(fname, pos, "verts", conn, offsets, 1, arrays, [], ascii, title)


def write_mesh(
    path: str | os.PathLike,
    triangles: np.ndarray,
    cell_data: Mapping[str, np.ndarray] | None = None,
    ascii: bool = False,
    title: str = "surrogate-cal mesh",
) -> None:
    """Write a triangle mesh as polydata (POINTS + POLYGONS), vertices unshared.

    Parameters
    ----------
    path : str or os.PathLike
        Output file, ``.vtk`` (legacy) or ``.vtp`` (XML); missing folders are created.
    triangles : np.ndarray, shape (m, 3, 3)
        Vertex coordinates (m); written as 3 m points, triangle i uses points 3i, 3i+1, 3i+2.
        m = 0 writes a valid empty file.
    cell_data : dict of str to np.ndarray, optional
        Per-triangle arrays, same shape and dtype rules as ``point_data`` of
        :func:`write_particles` with n = m.
    ascii : bool
        Write text instead of binary.
    title : str
        Legacy header title.
    """
    fname = os.fspath(path)
    tri = np.asarray(triangles, dtype=np.float64)
    if tri.ndim != 3 or tri.shape[1:] != (3, 3):
        raise ConfigError(
            f"VTK file '{fname}': triangles must have shape (m, 3, 3), got {tri.shape}"
        )
    m = tri.shape[0]
    arrays = _prepare_arrays(dict(cell_data or {}), m, fname, "cell_data")
    conn = np.arange(3 * m, dtype=np.int64)
    offsets = 3 * np.arange(1, m + 1, dtype=np.int64)
    _write_polydata(fname, tri.reshape(-1, 3), "polys", conn, offsets, 3, [], arrays, ascii, title)


def write_pvd(path: str | os.PathLike, entries: Sequence[tuple]) -> None:
    """Write a ParaView collection (.pvd) of files over time.

    Parameters
    ----------
    path : str or os.PathLike
        The .pvd file.
    entries : sequence of (time, filename) or (time, filename, part)
        Simulated time (s), file name relative to the .pvd's folder (as written into the file),
        and optionally an integer part: datasets with different parts at the same time are shown
        as blocks of one multiblock dataset (e.g. part 0 = particles, 1.. = walls).

    Notes
    -----
    ParaView's PVD reader only supports VTK XML files (.vtp, .vtu, ...). Entries that are legacy
    ``.vtk`` files are written but logged as a warning; use :func:`write_series` for those.
    """
    fname = os.fspath(path)
    rows = _check_entries(entries, fname)
    legacy = sorted({f for _, f, _ in rows if Path(f).suffix.lower() not in _XML_EXTENSIONS})
    if legacy:
        log.warning(
            "PVD file '%s' lists %d file(s) that are not VTK XML (e.g. '%s'); ParaView's PVD "
            "reader cannot open legacy .vtk files: write .vtp files or use write_series()",
            fname,
            len(legacy),
            legacy[0],
        )
    root = ET.Element(
        "VTKFile", {"type": "Collection", "version": "0.1", "byte_order": "LittleEndian"}
    )
    coll = ET.SubElement(root, "Collection")
    for t, f, part in rows:
        ET.SubElement(
            coll, "DataSet", {"timestep": repr(t), "group": "", "part": str(part), "file": f}
        )
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    _atomic_write(fname, ('<?xml version="1.0"?>\n' + body + "\n").encode("utf-8"))


def write_series(path: str | os.PathLike, entries: Sequence[tuple[float, str]]) -> None:
    """Write a ParaView file-series description (``<name>.vtk.series``, JSON).

    ParaView (>= 5.5) opens ``foo.vtk.series`` as one time-dependent dataset whose steps are the
    listed files (any format it reads, legacy ``.vtk`` included) at the listed times.

    Parameters
    ----------
    path : str or os.PathLike
        The series file; ParaView requires the name to be the data file extension plus
        ``.series``, e.g. ``particles.vtk.series``.
    entries : sequence of (time, filename)
        Simulated time (s) and file name relative to the series file's folder.
    """
    fname = os.fspath(path)
    if not fname.endswith(".series"):
        raise ConfigError(
            f"series file '{fname}' must end in '.series' (e.g. 'particles.vtk.series') or "
            f"ParaView will not recognise it"
        )
    rows = _check_entries(entries, fname)
    if any(part != 0 for _, _, part in rows):
        raise ConfigError(f"series file '{fname}': entries take no part; use one series per part")
    doc = {
        "file-series-version": "1.0",
        "files": [{"name": f, "time": t} for t, f, _ in rows],
    }
    _atomic_write(fname, (json.dumps(doc, indent=1) + "\n").encode("utf-8"))


# ----------------------------------------------------------------------------------------------
# Validation helpers
# ----------------------------------------------------------------------------------------------


def _as_points(x, fname: str, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1 and a.size == 0:
        a = a.reshape(0, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ConfigError(f"VTK file '{fname}': {what} must have shape (n, 3), got {a.shape}")
    return a


def _prepare_arrays(
    data: Mapping[str, np.ndarray], n: int, fname: str, what: str
) -> list[tuple[str, np.ndarray]]:
    """Validate data arrays; return (name, array) with float32 or int32 arrays of shape (n, k)."""
    out = []
    for key, val in data.items():
        if not isinstance(key, str) or not _NAME_RE.fullmatch(key):
            raise ConfigError(
                f"VTK file '{fname}': {what} name {key!r} is not allowed; use letters, digits and "
                f"_ . : + - [ ] ( ) only (no spaces)"
            )
        a = np.asarray(val)
        if a.shape == (n,):
            a = a.reshape(n, 1)
        if a.ndim != 2 or a.shape[0] != n or a.shape[1] not in (1, 2, 3, 4):
            raise ConfigError(
                f"VTK file '{fname}': {what} '{key}' must have shape ({n},) or ({n}, k) with k in "
                f"1..4, got {a.shape}"
            )
        if a.dtype == np.bool_ or np.issubdtype(a.dtype, np.integer):
            if a.size and (a.min() < _INT32.min or a.max() > _INT32.max):
                raise ConfigError(
                    f"VTK file '{fname}': {what} '{key}' has integers outside the int32 range "
                    f"[{a.min()}, {a.max()}]; convert it to float or reduce the values"
                )
            a = a.astype(np.int32)
        elif np.issubdtype(a.dtype, np.floating):
            a = a.astype(np.float32)
        else:
            raise ConfigError(
                f"VTK file '{fname}': {what} '{key}' has dtype {a.dtype}; only float, integer "
                f"and bool arrays can be written"
            )
        out.append((key, a))
    return out


def _check_entries(entries: Sequence[tuple], fname: str) -> list[tuple[float, str, int]]:
    rows = []
    for i, e in enumerate(entries):
        if not isinstance(e, (tuple, list)) or len(e) not in (2, 3):
            raise ConfigError(
                f"'{fname}': entry {i} must be (time, filename) or (time, filename, part), "
                f"got {e!r}"
            )
        t, f = float(e[0]), os.fspath(e[1])
        part = e[2] if len(e) == 3 else 0
        if not math.isfinite(t):
            raise ConfigError(f"'{fname}': entry {i} has a non-finite time {e[0]!r}")
        if isinstance(part, bool) or not isinstance(part, (int, np.integer)) or part < 0:
            raise ConfigError(f"'{fname}': entry {i} part must be an integer >= 0, got {part!r}")
        rows.append((t, Path(f).as_posix(), int(part)))
    return rows


def _atomic_write(fname: str, payload: bytes) -> None:
    """Write via a temporary file and rename, so a viewer never sees a half-written file."""
    p = Path(fname)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_bytes(payload)
    os.replace(tmp, p)


# ----------------------------------------------------------------------------------------------
# Serialisers
# ----------------------------------------------------------------------------------------------


def _write_polydata(
    fname: str,
    points: np.ndarray,
    kind: str,
    conn: np.ndarray,
    offsets: np.ndarray,
    per_cell: int,
    point_arrays: list[tuple[str, np.ndarray]],
    cell_arrays: list[tuple[str, np.ndarray]],
    ascii: bool,
    title: str,
) -> None:
    if Path(fname).suffix.lower() == ".vtp":
        payload = _xml_polydata(points, kind, conn, offsets, point_arrays, cell_arrays, ascii)
    else:
        payload = _legacy_polydata(
            points, kind, conn, per_cell, point_arrays, cell_arrays, ascii, title
        )
    _atomic_write(fname, payload)


def _legacy_block(a: np.ndarray, ascii: bool, per_line: int) -> bytes:
    """Data of a legacy section: big-endian binary or text, followed by a newline."""
    if ascii:
        flat = a.reshape(-1)
        if flat.size == 0:
            return b""
        fmt = "%d" if a.dtype.kind == "i" else "%.9g"
        rows = flat.reshape(-1, per_line) if flat.size % per_line == 0 else flat.reshape(-1, 1)
        return ("\n".join(" ".join(fmt % v for v in r) for r in rows) + "\n").encode("ascii")
    be = a.astype(a.dtype.newbyteorder(">"), copy=False)
    if a.size == 0:
        return b""
    return be.tobytes() + b"\n"


def _legacy_attributes(arrays: list[tuple[str, np.ndarray]], ascii: bool) -> list[bytes]:
    parts = []
    for key, a in arrays:
        vtype = "int" if a.dtype == np.int32 else "float"
        k = a.shape[1]
        if k == 3:
            parts.append(f"VECTORS {key} {vtype}\n".encode())
        else:
            parts.append(f"SCALARS {key} {vtype} {k}\nLOOKUP_TABLE default\n".encode())
        parts.append(_legacy_block(a, ascii, k))
    return parts


def _legacy_polydata(
    points: np.ndarray,
    kind: str,
    conn: np.ndarray,
    per_cell: int,
    point_arrays: list[tuple[str, np.ndarray]],
    cell_arrays: list[tuple[str, np.ndarray]],
    ascii: bool,
    title: str,
) -> bytes:
    title = title.replace("\n", " ").replace("\r", " ")[:255] or "vtk output"
    npts = points.shape[0]
    ncells = conn.shape[0] // per_cell
    if npts > _INT32.max // 2 or conn.shape[0] + ncells > _INT32.max:
        raise ConfigError(f"too many points ({npts}) for a legacy VTK file; split the output")
    cells = np.empty((ncells, per_cell + 1), dtype=np.int32)
    cells[:, 0] = per_cell
    cells[:, 1:] = conn.reshape(ncells, per_cell)
    section = "VERTICES" if kind == "verts" else "POLYGONS"
    parts = [
        f"# vtk DataFile Version 3.0\n{title}\n{'ASCII' if ascii else 'BINARY'}\n"
        f"DATASET POLYDATA\nPOINTS {npts} float\n".encode(),
        _legacy_block(points.astype(np.float32), ascii, 3),
        f"{section} {ncells} {cells.size}\n".encode(),
        _legacy_block(cells, ascii, per_cell + 1),
    ]
    if point_arrays:
        parts.append(f"POINT_DATA {npts}\n".encode())
        parts += _legacy_attributes(point_arrays, ascii)
    if cell_arrays:
        parts.append(f"CELL_DATA {ncells}\n".encode())
        parts += _legacy_attributes(cell_arrays, ascii)
    return b"".join(parts)


def _xml_array(parent: ET.Element, name: str | None, a: np.ndarray, ascii: bool) -> None:
    vtype = "Float32" if a.dtype.kind == "f" else "Int32"
    attrs = {"type": vtype}
    if name is not None:
        attrs["Name"] = name
    k = a.shape[1] if a.ndim == 2 else 1
    if k != 1:
        attrs["NumberOfComponents"] = str(k)
    el = ET.SubElement(parent, "DataArray", attrs)
    if ascii:
        el.set("format", "ascii")
        fmt = "%d" if a.dtype.kind == "i" else "%.9g"
        el.text = " ".join(fmt % v for v in a.reshape(-1))
    else:
        el.set("format", "binary")
        raw = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        el.text = base64.b64encode(np.uint32(len(raw)).astype("<u4").tobytes() + raw).decode()


def _xml_polydata(
    points: np.ndarray,
    kind: str,
    conn: np.ndarray,
    offsets: np.ndarray,
    point_arrays: list[tuple[str, np.ndarray]],
    cell_arrays: list[tuple[str, np.ndarray]],
    ascii: bool,
) -> bytes:
    npts = points.shape[0]
    ncells = offsets.shape[0]
    root = ET.Element(
        "VTKFile",
        {"type": "PolyData", "version": "0.1", "byte_order": "LittleEndian",
         "header_type": "UInt32"},
    )
    poly = ET.SubElement(root, "PolyData")
    piece = ET.SubElement(
        poly,
        "Piece",
        {
            "NumberOfPoints": str(npts),
            "NumberOfVerts": str(ncells if kind == "verts" else 0),
            "NumberOfLines": "0",
            "NumberOfStrips": "0",
            "NumberOfPolys": str(ncells if kind == "polys" else 0),
        },
    )
    for tag, arrays in (("PointData", point_arrays), ("CellData", cell_arrays)):
        attrs = {}
        scalars = [key for key, a in arrays if a.shape[1] == 1]
        if scalars:
            attrs["Scalars"] = scalars[0]
        sec = ET.SubElement(piece, tag, attrs)
        for key, a in arrays:
            _xml_array(sec, key, a, ascii)
    pts = ET.SubElement(piece, "Points")
    _xml_array(pts, "Points", points.astype(np.float32), ascii)
    cells = ET.SubElement(piece, "Verts" if kind == "verts" else "Polys")
    _xml_array(cells, "connectivity", conn.astype(np.int32), ascii)
    _xml_array(cells, "offsets", offsets.astype(np.int32), ascii)
    return ('<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n").encode()
