"""Read and write STL triangle meshes (ASCII and binary).

Meshes are plain float64 arrays of shape ``(n, 3, 3)``: triangle, vertex, xyz. Stored facet
normals are ignored on reading (many exporters write zeros or wrong ones); compute them from the
vertices with :func:`triangle_normals` when needed. Vertex order is kept as in the file.

Format detection (:func:`read_stl`): a file is binary when its size is exactly
``84 + 50 * n`` with ``n`` the little-endian uint32 in bytes 80:84, whatever its header says (some
exporters start binary headers with the word ``solid``). Otherwise it is parsed as ASCII, and if it
does not look like ASCII text it is reported as a truncated or corrupt binary file.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path
from typing import NoReturn

import numpy as np

from core.errors import ConfigError

__all__ = ["read_stl", "write_stl", "triangle_normals", "triangle_areas"]

log = logging.getLogger(__name__)

_BINARY_HEADER = 80
_BINARY_RECORD = 50
_BINARY_DTYPE = np.dtype(
    [("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")]
)
assert _BINARY_DTYPE.itemsize == _BINARY_RECORD

# A triangle is degenerate when twice its area is below DEGENERATE_REL_MESH * L**2 (L = diagonal of
# the mesh bounding box: zero area relative to the mesh size) or below DEGENERATE_REL_EDGE * e**2
# (e = its longest edge: collinear vertices up to float32 rounding, a needle of no width).
DEGENERATE_REL_MESH = 1e-12
DEGENERATE_REL_EDGE = 1e-6


def triangle_normals(triangles: np.ndarray) -> np.ndarray:
    """Unit normals of triangles, right-handed in the vertex order.

    Parameters
    ----------
    triangles : np.ndarray, shape (n, 3, 3)
        Vertex coordinates (m).

    Returns
    -------
    np.ndarray, shape (n, 3)
        Unit normal ``(v1 - v0) x (v2 - v0) / |...|``; zero for zero-area triangles.
    """
    tri = np.asarray(triangles, dtype=np.float64)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(cross, axis=1)
    out = np.zeros_like(cross)
    ok = norm > 0.0
    out[ok] = cross[ok] / norm[ok, None]
    return out


def triangle_areas(triangles: np.ndarray) -> np.ndarray:
    """Areas of triangles.

    Parameters
    ----------
    triangles : np.ndarray, shape (n, 3, 3)
        Vertex coordinates (m).

    Returns
    -------
    np.ndarray, shape (n,)
        Areas (m^2).
    """
    tri = np.asarray(triangles, dtype=np.float64)
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def read_stl(path: str | os.PathLike, scale: float = 1.0) -> np.ndarray:
    """Read an ASCII or binary STL file.

    Parameters
    ----------
    path : str or os.PathLike
        The STL file. A relative path is relative to the current working directory; callers that
        take paths from a scene file should resolve them against the scene file's folder first.
    scale : float
        Factor applied to every coordinate, e.g. 0.001 for a file in mm (-> m). Must be > 0.

    Returns
    -------
    np.ndarray, shape (n, 3, 3), float64
        Triangles (triangle, vertex, xyz) in m after scaling. Degenerate (zero-area) triangles are
        dropped with a logged warning.

    Raises
    ------
    ConfigError
        Missing file, bad scale, empty file or no triangles, truncated binary file, malformed ASCII
        (with the line number and text), non-finite coordinates, or only degenerate triangles.
    """
    name = os.fspath(path)
    if not isinstance(scale, (int, float, np.integer, np.floating)) or isinstance(scale, bool):
        raise ConfigError(
            f"STL file '{name}': scale must be a number > 0 (e.g. 0.001 for a file in mm), "
            f"got {scale!r}"
        )
    if not (math.isfinite(float(scale)) and float(scale) > 0.0):
        raise ConfigError(
            f"STL file '{name}': scale must be a finite number > 0 (e.g. 0.001 for a file in mm, "
            f"1 for a file in m), got {scale!r}"
        )
    p = Path(name)
    if not p.exists():
        raise ConfigError(
            f"STL file '{name}' not found (resolved to {p.resolve()}); check the path "
            f"(relative paths are relative to the scene file's folder)"
        )
    if not p.is_file():
        raise ConfigError(f"STL file '{name}' (resolved to {p.resolve()}) is not a regular file")
    data = p.read_bytes()
    if len(data) == 0:
        raise ConfigError(f"STL file '{name}' is empty (0 bytes); re-export the mesh")

    if _is_binary(data):
        tri = _parse_binary(data, name)
    else:
        text = _as_text(data)
        if text is None or not text.lstrip().lower().startswith("solid"):
            tri = _binary_size_error(data, name, text)
        else:
            tri = _parse_ascii(text, name)

    if tri.shape[0] == 0:
        raise ConfigError(f"STL file '{name}' contains zero triangles; re-export the mesh")
    if not np.all(np.isfinite(tri)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(tri.reshape(-1, 9)), axis=1))[0])
        raise ConfigError(
            f"STL file '{name}': triangle {bad} has a non-finite coordinate "
            f"{tri[bad].tolist()}; all coordinates must be finite numbers, repair the mesh"
        )
    tri = tri * float(scale)
    return _drop_degenerate(tri, name)


def write_stl(
    path: str | os.PathLike,
    triangles: np.ndarray,
    binary: bool = True,
    name: str = "mesh",
) -> None:
    """Write triangles to an STL file with computed unit normals.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; its folder must exist.
    triangles : np.ndarray, shape (n, 3, 3)
        Vertex coordinates (written as given, no unit conversion; m in this project).
    binary : bool
        Binary (float32, compact) if True, else ASCII with 17 significant digits (exact float64
        round trip).
    name : str
        Solid name (ASCII) or header text (binary, truncated to fit 80 bytes). One line, no newline.

    Raises
    ------
    ConfigError
        Wrong array shape, non-finite coordinates or a name with a line break.
    """
    fname = os.fspath(path)
    tri = np.asarray(triangles, dtype=np.float64)
    if tri.ndim != 3 or tri.shape[1:] != (3, 3):
        raise ConfigError(
            f"write_stl('{fname}'): triangles must have shape (n, 3, 3), got {tri.shape}"
        )
    if not np.all(np.isfinite(tri)):
        raise ConfigError(f"write_stl('{fname}'): triangles contain non-finite coordinates")
    if "\n" in name or "\r" in name:
        raise ConfigError(f"write_stl('{fname}'): name must be one line, got {name!r}")
    normals = triangle_normals(tri)
    if binary:
        header = f"binary STL {name}".encode("ascii", "replace")[:_BINARY_HEADER]
        rec = np.zeros(tri.shape[0], dtype=_BINARY_DTYPE)
        rec["normal"] = normals
        rec["vertices"] = tri
        with open(fname, "wb") as f:
            f.write(header.ljust(_BINARY_HEADER, b" "))
            f.write(np.uint32(tri.shape[0]).astype("<u4").tobytes())
            f.write(rec.tobytes())
    else:
        lines = [f"solid {name}"]
        for nrm, t in zip(normals, tri):
            lines.append(f"  facet normal {nrm[0]:.9e} {nrm[1]:.9e} {nrm[2]:.9e}")
            lines.append("    outer loop")
            for v in t:
                lines.append(f"      vertex {v[0]:.17g} {v[1]:.17g} {v[2]:.17g}")
            lines.append("    endloop")
            lines.append("  endfacet")
        lines.append(f"endsolid {name}")
        with open(fname, "w", encoding="ascii", newline="\n") as f:
            f.write("\n".join(lines))
            f.write("\n")


# ----------------------------------------------------------------------------------------------
# Internals
# ----------------------------------------------------------------------------------------------


def _is_binary(data: bytes) -> bool:
    if len(data) < _BINARY_HEADER + 4:
        return False
    n = int.from_bytes(data[80:84], "little")
    return len(data) == _BINARY_HEADER + 4 + _BINARY_RECORD * n


def _as_text(data: bytes) -> str | None:
    """The file as text, or None if it has bytes no ASCII STL contains."""
    if b"\x00" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _parse_binary(data: bytes, name: str) -> np.ndarray:
    n = int.from_bytes(data[80:84], "little")
    rec = np.frombuffer(data, dtype=_BINARY_DTYPE, count=n, offset=_BINARY_HEADER + 4)
    return rec["vertices"].astype(np.float64)


def _binary_size_error(data: bytes, name: str, text: str | None) -> np.ndarray:
    size = len(data)
    if size < _BINARY_HEADER + 4:
        raise ConfigError(
            f"STL file '{name}' is neither ASCII STL (it does not start with 'solid') nor binary "
            f"STL (only {size} bytes, a binary STL has at least 84: an 80-byte header and a "
            f"triangle count); the file is truncated or not an STL file, re-export it"
        )
    n = int.from_bytes(data[80:84], "little")
    expected = _BINARY_HEADER + 4 + _BINARY_RECORD * n
    complete = (size - _BINARY_HEADER - 4) // _BINARY_RECORD
    raise ConfigError(
        f"STL file '{name}' is a truncated or corrupt binary STL: its header says {n} triangles, "
        f"which needs 84 + 50*{n} = {expected} bytes, but the file has {size} bytes "
        f"(room for {complete} complete triangles); re-export or re-copy the file"
    )


def _parse_ascii(text: str, name: str) -> np.ndarray:
    """Parse ASCII STL with a small state machine; errors name the line number and its text."""
    verts: list[tuple[float, float, float]] = []
    state = "top"  # top -> solid -> facet -> loop -> (endloop) facet_done -> solid -> top
    n_in_loop = 0
    facet_line = 0
    saw_solid = False

    def fail(lineno: int, line: str, why: str) -> NoReturn:
        raise ConfigError(f"STL file '{name}', line {lineno}: {why}; the line is {line.strip()!r}")

    for lineno, line in enumerate(text.splitlines(), start=1):
        tok = line.split()
        if not tok:
            continue
        key = tok[0].lower()
        if state == "top":
            if key != "solid":
                fail(lineno, line, "expected 'solid <name>' to start a solid")
            state = "solid"
            saw_solid = True
        elif state == "solid":
            if key == "facet":
                if len(tok) != 5 or tok[1].lower() != "normal":
                    fail(lineno, line, "expected 'facet normal nx ny nz'")
                for t in tok[2:]:
                    if not _is_float(t):
                        fail(lineno, line, f"facet normal component {t!r} is not a number")
                state = "facet"
                facet_line = lineno
            elif key == "endsolid":
                state = "top"
            else:
                fail(lineno, line, "expected 'facet normal ...' or 'endsolid'")
        elif state == "facet":
            if key != "outer" or len(tok) != 2 or tok[1].lower() != "loop":
                fail(lineno, line, "expected 'outer loop' after 'facet normal'")
            state = "loop"
            n_in_loop = 0
        elif state == "loop":
            if key == "vertex":
                if len(tok) != 4:
                    fail(lineno, line, f"a vertex line needs 3 coordinates, got {len(tok) - 1}")
                try:
                    xyz = (float(tok[1]), float(tok[2]), float(tok[3]))
                except ValueError:
                    bad = next(t for t in tok[1:] if not _is_float(t))
                    fail(lineno, line, f"vertex coordinate {bad!r} is not a number")
                if not all(math.isfinite(c) for c in xyz):
                    fail(lineno, line, "vertex coordinates must be finite (no nan/inf)")
                n_in_loop += 1
                if n_in_loop > 3:
                    fail(
                        lineno,
                        line,
                        f"the facet starting on line {facet_line} has more than 3 vertices "
                        f"(only triangles are allowed; triangulate the mesh before export)",
                    )
                verts.append(xyz)
            elif key == "endloop":
                if n_in_loop != 3:
                    fail(
                        lineno,
                        line,
                        f"the facet starting on line {facet_line} has {n_in_loop} vertices, "
                        f"a triangle needs exactly 3",
                    )
                state = "facet_done"
            else:
                fail(lineno, line, "expected 'vertex x y z' or 'endloop'")
        elif state == "facet_done":
            if key != "endfacet":
                fail(lineno, line, "expected 'endfacet' after 'endloop'")
            state = "solid"

    if not saw_solid:
        raise ConfigError(f"STL file '{name}' has no 'solid' line; not an ASCII STL file")
    if state != "top":
        what = {"solid": "'endsolid'", "facet": "'outer loop'", "loop": "'endloop'",
                "facet_done": "'endfacet'"}[state]
        raise ConfigError(
            f"STL file '{name}' ends early (line {len(text.splitlines())}): expected {what}; "
            f"the file is truncated, re-export it"
        )
    return np.asarray(verts, dtype=np.float64).reshape(-1, 3, 3)


def _is_float(t: str) -> bool:
    try:
        float(t)
    except ValueError:
        return False
    return True


def _drop_degenerate(tri: np.ndarray, name: str) -> np.ndarray:
    pts = tri.reshape(-1, 3)
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    twice_area = 2.0 * triangle_areas(tri)
    edges = np.stack(
        [tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1], tri[:, 0] - tri[:, 2]], axis=1
    )
    emax2 = np.max(np.sum(edges * edges, axis=2), axis=1)
    bad = (twice_area <= DEGENERATE_REL_MESH * diag * diag) | (
        twice_area <= DEGENERATE_REL_EDGE * emax2
    )
    n_bad = int(np.count_nonzero(bad))
    if n_bad == tri.shape[0]:
        raise ConfigError(
            f"STL file '{name}': all {n_bad} triangles are degenerate (zero area: repeated or "
            f"collinear vertices); the mesh has no surface, re-export it"
        )
    if n_bad:
        log.warning(
            "STL file '%s': dropped %d of %d degenerate (zero-area) triangles",
            name,
            n_bad,
            tri.shape[0],
        )
        tri = tri[~bad]
    return tri
