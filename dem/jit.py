"""The one place where numba compilation flags are set.

Every kernel in `dem/` is decorated with `kernel` (serial), `inline_kernel` (serial, inlined
into its callers) or `parallel_kernel` (may use ``prange``). ``fastmath`` is restricted so that NaN/Inf checks stay meaningful: the flags allow
contraction (fused multiply-add) and ignoring the sign of zero, but not re-association (it made
cached and freshly compiled code disagree), nor the assumption that no NaN or Inf occurs, nor reciprocal
or approximate arithmetic (see FASTMATH). Results are
deterministic for a given binary because no kernel relies on a thread-order-dependent
reduction of floating-point values (see docs/engine.md, "Determinism").

Environment:
- ``SURROGATE_CAL_NO_CACHE=1`` disables numba's on-disk cache (default: on).
- The cache lives in ``$SURROGATE_CAL_CACHE`` (default ``~/.cache/surrogate-cal/numba``), in a
  sub-folder named by a hash of every engine source file that compiled code depends on (files
  with kernels, and files marked ``# kernel constants``, this one included: its flags are compiled
  into every kernel). numba only checks the timestamp of the
  file that defines a function, not of the kernels it calls from other files, so without this a
  changed contact law could run with a stale compiled time loop; with it, any change to `dem/`
  (an edit or an upgrade) compiles afresh once (about 20 s) and the next runs load from cache.
- ``NUMBA_DISABLE_JIT=1`` runs every kernel as plain Python (slow; for debugging and tests).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba


def engine_sources() -> list[Path]:
    """The engine's source files that compiled code depends on (relative to `dem/`): those with
    kernels, and those marked as holding constants that kernels read (a line "# kernel
    constants" in the file; this one is, for FASTMATH)."""
    root = Path(__file__).resolve().parent
    out = []
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if any(mark in text for mark in (b"@kernel", b"@parallel_kernel", b"@inline_kernel", b"# kernel constants")):
            out.append(path.relative_to(root))
    return out


def _engine_source_hash() -> str:
    root = Path(__file__).resolve().parent
    h = hashlib.sha256(numba.__version__.encode())
    for rel in engine_sources():
        h.update(str(rel).encode())
        h.update((root / rel).read_bytes())
    return h.hexdigest()[:16]


CACHE_DIR = Path(os.environ.get("SURROGATE_CAL_CACHE", Path.home() / ".cache" / "surrogate-cal" / "numba")) / _engine_source_hash()
if "NUMBA_CACHE_DIR" not in os.environ:
    numba.config.CACHE_DIR = str(CACHE_DIR)

# numba's default "workqueue" layer costs ~130 us per parallel region on this machine kind;
# OpenMP (libgomp) costs ~2 us, which matters with several regions per time step.
numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]

# No "arcp" (division as multiplication by the reciprocal): for the subnormal numbers that decaying
# contact histories reach (1e-150 m and below) the reciprocal overflows and 0 * inf gives NaN.
# No "afn" either (approximate sqrt/exp), so kernels agree with their NumPy references.
# No "reassoc": with it LLVM re-associated sums differently in the in-process JIT and in the object
# code numba caches, so a run gave other results in a process that compiled the engine than in one
# that loaded it (docs/engine.md, "Determinism"); without it both agree and the bench is as fast.
# kernel constants: this file's flags are compiled into every kernel, so it is part of the cache hash.
FASTMATH = {"nsz", "contract"}
CACHE = os.environ.get("SURROGATE_CAL_NO_CACHE", "0") != "1"


def kernel(fn):
    """Compile ``fn`` as a serial numba kernel with the project's flags."""
    return numba.njit(cache=CACHE, fastmath=FASTMATH, nogil=True)(fn)


def inline_kernel(fn):
    """Compile ``fn`` as a serial kernel that numba inlines into its callers (numba IR level).

    For a large function called in a hot loop (the contact law): left to LLVM it stays a call,
    whose two dozen arguments and tuple of results go through memory, which cost 18 % of the
    pair loop.
    """
    return numba.njit(cache=CACHE, fastmath=FASTMATH, nogil=True, inline="always")(fn)


def parallel_kernel(fn):
    """Compile ``fn`` as a numba kernel whose ``prange`` loops run on numba's thread pool."""
    return numba.njit(cache=CACHE, fastmath=FASTMATH, nogil=True, parallel=True)(fn)


def set_threads(threads: int | None) -> int:
    """Set numba's thread count (None = all available) and return the count in use."""
    n = numba.config.NUMBA_NUM_THREADS if threads is None else int(threads)
    if n < 1 or n > numba.config.NUMBA_NUM_THREADS:
        from core.errors import ConfigError

        raise ConfigError(
            f"threads: {threads!r} is not allowed; use an integer from 1 to "
            f"{numba.config.NUMBA_NUM_THREADS} (the cores numba sees) or leave it unset"
        )
    numba.set_num_threads(n)
    return n


_layer_checked = False


def check_threading_layer() -> None:
    """Warn once if numba did not get its OpenMP layer (call after a parallel kernel ran).

    The fallbacks cost ~100x more per parallel region, which dominates small simulations.
    """
    global _layer_checked
    if _layer_checked:
        return
    _layer_checked = True
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel region has run yet
        _layer_checked = False
        return
    if layer != "omp":
        import logging

        logging.getLogger(__name__).warning(
            "numba runs on its %r threading layer, not OpenMP: every parallel region costs "
            "~100 us instead of ~2 us and small simulations run many times slower. Install the "
            "GNU OpenMP runtime (Debian/Ubuntu: apt-get install libgomp1) and start again.",
            layer,
        )
