"""Slow: the LIGGGHTS peer pile (3000 spheres, 1.5 s) poured by our engine has LIGGGHTS' angle.

LIGGGHTS 3.8 gives 26.6 +- 1.4 deg (5 seeds) with the flank-fit procedure of
tools/liggghts_pile_compare.py; our engine 26.6 +- 2.6 deg (docs/liggghts_pile.md). One run
scatters by about 2 deg (sd), so a single run is accepted within 26.6 +- 5 deg (about 2 sd of the
pair difference); outside that band something in the contact model, the mesh walls or the
insertion has changed. About 2.5 minutes on one core.
"""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_peer_pile_angle_matches_liggghts(tmp_path):
    from dem.runner import run_scene

    spec = importlib.util.spec_from_file_location("pile_compare", ROOT / "tools" / "liggghts_pile_compare.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    res = run_scene(ROOT / "scenes" / "liggghts_pile.yaml", tmp_path / "ours")
    assert res.removed < 30
    m = tool.measure_pile(tool.read_ours(tmp_path / "ours"))
    assert m["spheres_in_funnel"] == 0
    assert abs(m["angle_mean_deg"] - 26.6) < 5.0, m
    assert 0.024 < m["pile_height_m"] < 0.034
