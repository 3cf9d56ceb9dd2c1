"""Property-based fuzzing (hypothesis) of every input a user writes: experiment configs and their
presets, ``--set`` assignments, measurement CSVs, scene YAML and STL files.

Property: the loader either returns a valid result or raises the project's own error
(`core.errors.SurrogateCalError`: ConfigError for input) whose message names the file (and, for a
changed key, a part of its key path); never another exception (a traceback), never a hang.

The default suite runs ``SURROGATE_CAL_FUZZ_EXAMPLES`` examples per input kind (default 40, with a
fixed derandomised seed, so CI runs are reproducible). The long run, documented in docs/testing.md:

    SURROGATE_CAL_FUZZ_EXAMPLES=2000 SURROGATE_CAL_FUZZ_RANDOM=1 python -m pytest tests/dem/test_fuzz_inputs.py
"""

from __future__ import annotations

import copy
import math
import os
import struct

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from core.errors import SurrogateCalError  # noqa: E402
from core.validation import read_yaml  # noqa: E402
from dem.scene import parse_scene
from dem.walls.stl import read_stl  # noqa: E402
from experiments import get_experiment  # noqa: E402
from experiments.config import load_config, parse_assignment, resolve, set_value  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAPER = os.path.join(ROOT, "configs", "paper.yaml")
LOOP = os.path.join(ROOT, "configs", "loop.yaml")
SCENE = os.path.join(ROOT, "scenes", "demo_pile.yaml")
EXAMPLES = int(os.environ.get("SURROGATE_CAL_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=os.environ.get("SURROGATE_CAL_FUZZ_RANDOM") != "1",
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
                database=None)

# values a user can mistype into any slot
NASTY = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, -1, 1e300, -1e-300, 1e9, 2.6, 250.0]),
    st.text(max_size=12), st.sampled_from(["nan", "inf", "-inf", "1e999", "0x10", "1,5", "", " ", "abc", "éè"]),
    st.lists(st.floats(allow_nan=True), max_size=4), st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


def _leaves(node, path=()):
    """Every dotted path of a nested mapping/list (leaves and inner nodes)."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(path + (k,))
            out.extend(_leaves(v, path + (k,)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(path + (i,))
            out.extend(_leaves(v, path + (i,)))
    return out


def _mutate(data, path, op, value):
    node = data
    for part in path[:-1]:
        node = node[part]
    last = path[-1]
    if op == "delete":
        del node[last]
    elif op == "replace":
        node[last] = value
    elif op == "add" and isinstance(node, dict):
        node[f"{last}_typo"] = value
    else:
        node[last] = value


def _must_be_ours(exc: BaseException, source: str, path=()) -> None:
    assert isinstance(exc, SurrogateCalError), f"{type(exc).__name__} escaped: {exc}"
    text = str(exc)
    assert text.strip(), "an empty error message"
    assert "Traceback" not in text
    if source:
        assert source in text, f"the message does not name {source}: {text}"
    if path:
        parts = [str(p) for p in path if not isinstance(p, int)]
        assert any(p in text for p in parts) or "preset" in text, f"no part of {path} named: {text}"


def _mutated_loads_or_fails_clearly(data, path, op, value, load, source, name_key=False):
    """Apply one mutation to a copy of ``data`` and load it: a result, or our error naming
    ``source`` (and, with ``name_key``, a part of the changed key)."""
    data = copy.deepcopy(data)
    _mutate(data, path, op, value)
    try:
        load(data)
    except Exception as exc:  # noqa: BLE001 - the property is about which exceptions escape
        _must_be_ours(exc, source, path if name_key and op != "add" else ())


def _resolve_all(raw):
    """Resolve every experiment of the (fuzzed) config with no preset and its first preset; a
    section the fuzzing turned into something else is resolved as the repose test's."""
    exps, presets = raw.get("experiments"), raw.get("presets")
    names = [n for n in exps if n in ("repose", "sliding", "draft")] if isinstance(exps, dict) else ["repose"]
    for name in names or ["repose"]:
        for preset in [None, *(list(presets) if isinstance(presets, dict) else [])][:2]:
            resolve(raw, name, preset, (), get_experiment(name).Settings)


PAPER_RAW = load_config(PAPER)
PAPER_PATHS = [p for p in _leaves({k: v for k, v in PAPER_RAW.items() if k != "_source"})]


@FUZZ
@given(st.sampled_from(PAPER_PATHS), st.sampled_from(["replace", "delete", "add"]), NASTY)
def test_fuzz_config_keys(path, op, value):
    _mutated_loads_or_fails_clearly(PAPER_RAW, path, op, value, _resolve_all, PAPER, name_key=True)


@FUZZ
@given(st.integers(0, 10**6), st.sampled_from(["delete", "insert", "swap"]),
       st.sampled_from(list(":-[]{}'\"\t #&*!|>%@`,\n ")))
def test_fuzz_config_yaml_text(tmp_path_factory, pos, op, ch):
    """Edits of the YAML text itself: a broken file gives its line, a valid one resolves or fails clearly."""
    text = open(PAPER, encoding="utf-8").read()
    i = pos % len(text)
    text = {"delete": text[:i] + text[i + 1:], "insert": text[:i] + ch + text[i:],
            "swap": text[:i] + ch + text[i + 1:]}[op]
    path = tmp_path_factory.mktemp("cfg") / "paper.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        _resolve_all(load_config(path))
    except Exception as exc:  # noqa: BLE001
        _must_be_ours(exc, "")
        assert "paper.yaml" in str(exc) or "config" in str(exc), str(exc)


SET_KEYS = st.one_of(st.sampled_from([".".join(map(str, p)) for p in PAPER_PATHS if all(isinstance(x, str) for x in p)]),
                     st.text(alphabet="abcxyz_.[]0123456789", max_size=30))
SET_VALUES = st.one_of(st.text(max_size=20), st.sampled_from(["0.5", "[1, 2]", "{a: 1}", "nan", "1e999", "-3", "null",
                                                             "true", "[", "'x", ": :", "*a", "!!python/object x"]))


@FUZZ
@given(SET_KEYS, st.sampled_from(["=", "", "==", " = "]), SET_VALUES)
def test_fuzz_set_assignments(key, sep, value):
    try:
        name, v = parse_assignment(f"{key}{sep}{value}")
        raw = copy.deepcopy(PAPER_RAW)
        set_value(raw, name, v)
        _resolve_all(raw)
    except Exception as exc:  # noqa: BLE001
        _must_be_ours(exc, "")


LOOP_RAW = load_config(LOOP)
CSV_COLUMNS = ["test", "quantity", "value", "std", "n", "role", "experiments.repose.sample.mass",
               "experiments.sliding.sample.mass", "mass_g", "unknown_column", "", "value"]
CSV_CELLS = st.one_of(st.sampled_from(["repose", "sliding", "draft", "angle_of_repose", "sliding_angle", "calibrate",
                                       "validate", "0.2", "0.02", "200", "5", "nan", "inf", "-1", "0", "1e9", "",
                                       "abc", "3,5", "\"q\"", "37.5"]),
                      st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=6))


@FUZZ
@given(st.lists(st.sampled_from(CSV_COLUMNS), min_size=0, max_size=9),
       st.lists(st.lists(CSV_CELLS, max_size=9), max_size=6),
       st.sampled_from([",", ";", "\t"]), st.sampled_from(["utf-8", "utf-8-sig", "latin-1"]),
       st.booleans())
def test_fuzz_measurement_csv(tmp_path_factory, header, rows, delim, encoding, comment):
    from surrogate_cal.loop.measurements import load_measurements

    lines = (["# a comment"] if comment else []) + [delim.join(header)] + [delim.join(r) for r in rows]
    path = tmp_path_factory.mktemp("ms") / "m.csv"
    path.write_bytes("\n".join(lines).encode(encoding, errors="replace"))
    try:
        ms = load_measurements(path, LOOP_RAW, preset="fast")
    except Exception as exc:  # noqa: BLE001
        _must_be_ours(exc, "m.csv")
    else:
        for m in ms:  # what loads is usable: finite values and uncertainties
            assert math.isfinite(m.value) and math.isfinite(m.sigma) and m.sigma >= 0


SCENE_DATA, _ = read_yaml(SCENE)
SCENE_PATHS = _leaves(SCENE_DATA)


@FUZZ
@given(st.sampled_from(SCENE_PATHS), st.sampled_from(["replace", "delete", "add"]), NASTY)
def test_fuzz_scene_keys(path, op, value):
    load = lambda d: parse_scene(d, base_dir=os.path.dirname(SCENE), _source="scene demo_pile.yaml")  # noqa: E731
    _mutated_loads_or_fails_clearly(SCENE_DATA, path, op, value, load, "demo_pile.yaml")


def _binary_stl(tris: np.ndarray, count: int | None = None) -> bytes:
    n = len(tris) if count is None else count
    out = bytearray(b"fuzz".ljust(80, b" ") + struct.pack("<I", n & 0xFFFFFFFF))
    for t in tris:
        out += struct.pack("<3f", 0.0, 0.0, 0.0) + struct.pack("<9f", *np.asarray(t, np.float32).ravel()) + b"\0\0"
    return bytes(out)


def _ascii_stl(tris: np.ndarray) -> bytes:
    lines = ["solid fuzz"]
    for t in tris:
        lines += ["facet normal 0 0 0", " outer loop"] + [f"  vertex {v[0]!r} {v[1]!r} {v[2]!r}" for v in t] + \
                 [" endloop", "endfacet"]
    lines.append("endsolid fuzz")
    return "\n".join(lines).encode()


COORD = st.one_of(st.floats(-1.0, 1.0), st.sampled_from([0.0, 1.0, float("nan"), float("inf"), 1e38, -1e-45]))
TRIS = st.lists(st.lists(st.lists(COORD, min_size=3, max_size=3), min_size=3, max_size=3), max_size=6).map(
    lambda t: np.array(t, float).reshape(-1, 3, 3))


@FUZZ
@given(TRIS, st.sampled_from(["binary", "ascii"]), st.integers(0, 400), st.sampled_from(["none", "truncate", "count",
                                                                                       "junk"]),
       st.sampled_from([1.0, 0.001, 0.0, -1.0, float("nan")]))
def test_fuzz_stl_files(tmp_path_factory, tris, kind, cut, damage, scale):
    data = _binary_stl(tris) if kind == "binary" else _ascii_stl(tris)
    if damage == "truncate":
        data = data[: max(0, len(data) - 1 - cut)]
    elif damage == "count" and kind == "binary":
        data = _binary_stl(tris, count=len(tris) + 1 + cut)
    elif damage == "junk":
        i = cut % max(len(data), 1)
        data = data[:i] + bytes([(cut * 37) % 256]) * 3 + data[i:]
    path = tmp_path_factory.mktemp("stl") / "tool.stl"
    path.write_bytes(data)
    try:
        out = read_stl(path, scale)
    except Exception as exc:  # noqa: BLE001
        _must_be_ours(exc, "tool.stl")
    else:  # what is read is a usable mesh: finite, non-degenerate triangles
        assert out.ndim == 3 and out.shape[1:] == (3, 3) and len(out) >= 1 and np.isfinite(out).all()
        area = np.linalg.norm(np.cross(out[:, 1] - out[:, 0], out[:, 2] - out[:, 0]), axis=1)
        assert (area > 0).all()

