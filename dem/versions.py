"""Software versions behind a result (every report states them)."""

from __future__ import annotations

import platform
import sys


def software_versions() -> dict[str, str]:
    """Versions of Python, this package and the numerical libraries it relies on."""
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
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
