"""Software versions behind a result (every report states them), and the engine version that
every stored run records (`engine_version`)."""

from __future__ import annotations

import ast
import functools
import hashlib
import platform
import sys
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]

# Source trees whose code decides a run's numbers, and the files in them that cannot (paths
# relative to the repository root). Everything else in the trees counts, new files included: a
# file counted by mistake only costs a rerun, a file missed would let stale runs be reused.
ENGINE_TREES = ("core", "dem", "experiments")  # core: the validation kit parses every number
NOT_ENGINE = (
    "dem/output/",                   # CSV/Parquet/VTK writers: they write files, nothing reads them back into a result
    "dem/bench.py",                  # the benchmark case, not on any experiment's path
    "dem/runner.py",                 # `surrogate-cal simulate` (scene files); experiments do not use it
    "core/errors.py",                # exception classes only
    "dem/deadline.py",               # a run's wall-time limit: it stops runs, a stored result never depends on it
    "dem/versions.py",               # this file: it states versions, computes nothing
    "core/figures.py",               # matplotlib plumbing for the PNG figures
)


def _code(path: Path) -> bytes:
    """A Python file's code without its docstrings, comments and layout (its AST), so that an edit
    to documentation alone keeps the version; the raw bytes if it does not parse."""
    src = path.read_bytes()
    try:
        tree = ast.parse(src)
    except SyntaxError:
        return src
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree).encode()


def engine_files() -> list[str]:
    """The files (relative to the repository root) whose code `engine_version` hashes besides the
    kernel files: every ``*.py`` under `ENGINE_TREES` except those under `NOT_ENGINE` and the
    kernel files themselves (`dem.jit.engine_sources`, hashed byte for byte)."""
    from .jit import engine_sources

    kernels = {f"dem/{p.as_posix()}" for p in engine_sources()}
    out = []
    for tree in ENGINE_TREES:
        for path in sorted((_ROOT / tree).rglob("*.py")):
            rel = path.relative_to(_ROOT).as_posix()
            if rel not in kernels and not any(rel == x or (x.endswith("/") and rel.startswith(x)) for x in NOT_ENGINE):
                out.append(rel)
    return out


@functools.cache
def engine_version() -> str:
    """The version of the code that makes a run's numbers, e.g. ``"3f9c0a1b2c3d4e5f numba-0.60.0
    numpy-2.0.2"``; computed once per process. The results store records it with every run and a
    sweep does not reuse a run another version made (docs/calibration.md, "Engine version").

    Rule: a SHA-256 (first 16 hex digits) of
    - the kernel files, byte for byte, with numba's version: the hash `dem.jit` names numba's cache
      folder by (the files `dem.jit.engine_sources` lists: those with compiled kernels or marked as
      holding kernel constants), so any edit there is a new engine;
    - every other ``*.py`` of `dem/` and `experiments/` (scene building, contact models, walls,
      insertion, effects, the virtual tests and their read-outs in `experiments/measure/`) except
      `NOT_ENGINE` (output writers, the benchmark, the scene-file runner, exception classes, this
      file, figure plumbing), each by its code without docstrings and comments (`_code`), so a
      documentation edit keeps the version;
    - numpy's version (numba's is in the kernel hash; both are also written out for the reader).
    Configs are not in it: the run key already hashes the resolved config.
    """
    import numba
    import numpy

    from .jit import _engine_source_hash

    h = hashlib.sha256(_engine_source_hash().encode())
    h.update(numpy.__version__.encode())
    for rel in engine_files():
        h.update(rel.encode() + b"\0" + _code(_ROOT / rel) + b"\0")
    return f"{h.hexdigest()[:16]} numba-{numba.__version__} numpy-{numpy.__version__}"


def software_versions() -> dict[str, str]:
    """Versions of Python, this package, the engine (`engine_version`) and the numerical libraries
    it relies on."""
    out = {"python": sys.version.split()[0], "platform": platform.platform(), "engine": engine_version()}
    try:
        from importlib.metadata import version

        out["surrogate-cal"] = version("surrogate-cal")
    except Exception:  # not installed (running from a checkout)
        out["surrogate-cal"] = "checkout"
    for mod in ("numpy", "numba", "scipy", "pandas", "pydantic"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:
            out[mod] = "missing"
    try:
        import numba

        out["numba_threading_layer"] = numba.threading_layer()
    except Exception:
        out["numba_threading_layer"] = "not initialised"
    return out
