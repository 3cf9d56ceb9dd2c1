"""The study of a command (surrogate_cal.study.Study): sections validated once, the designs only the chain
needs, one store shared by several output folders; the progress lines written off a terminal."""

import io
import json

import pytest
import yaml

from core.errors import ConfigError
from experiments.config import load_config
from helpers.configs import toy_sweep_config
from surrogate_cal.cli import main
from surrogate_cal.cli.common import ProgressLines, progress_bars
from surrogate_cal.study import Study


def test_a_section_is_validated_once_and_kept(tmp_path):
    study = Study(load_config(toy_sweep_config(tmp_path)), None, tmp_path / "out")
    assert study.calibration is study.calibration  # validated on first use, then the same object
    assert study.store_path == tmp_path / "out" / "results.sqlite" and study.store is study.store
    assert study.chosen_preset == study.raw.get("default_preset")
    with pytest.raises(ConfigError, match="no model section"):
        study.model  # a section the config lacks is named when a command needs it


def test_the_loop_needs_no_designs_the_chain_does(tmp_path):
    raw = load_config(toy_sweep_config(tmp_path))
    raw["calibration"] = {"store": "runs.sqlite", "surrogates": {"quick": {"kind": "gp", "restarts": 1}}}
    study = Study(raw, None, tmp_path / "out")
    assert study.calibration.designs == {} and study.store_path.name == "runs.sqlite"
    with pytest.raises(ConfigError, match=r"calibration.designs: none given; the calibration chain .* needs at least "
                                          r"one; fix:"):
        study.designs
    cfg = tmp_path / "nodesigns.yaml"
    cfg.write_text(yaml.safe_dump({k: v for k, v in raw.items() if k != "_source"}))
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "o"), "--workers", "1"]) == 2


def test_one_store_serves_several_output_folders(tmp_path, capsys):
    cfg = toy_sweep_config(tmp_path, center=1)
    store = tmp_path / "shared.sqlite"
    first = ["sweep", str(cfg), "--out", str(tmp_path / "a"), "--store", str(store), "--workers", "1", "--json"]
    assert main(first) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "b"), "--store", str(store), "--workers", "1",
                 "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["ran"] == a["total"] > 0 and b["ran"] == 0 and b["cached"] == b["total"] == a["total"]
    assert a["store"] == b["store"] == str(store)
    assert not (tmp_path / "a" / "results.sqlite").exists() and not (tmp_path / "b" / "results.sqlite").exists()


class _Clock:
    t = 0.0

    def __call__(self):
        return self.t


def test_progress_off_a_terminal_is_lines_at_most_every_interval_and_at_the_end():
    out, clock = io.StringIO(), _Clock()
    with ProgressLines(out, every_s=30.0, clock=clock) as p:
        a = p.add_task("sweep toy", total=10)
        b = p.add_task("verify", total=3)
        for i in range(1, 11):
            clock.t = 7.0 * i
            p.update(a, completed=i, description=f"sweep toy: {i} done")
        clock.t = 80.0
        p.update(b, completed=1, description="verify: 1 done")
        clock.t = 85.0
        p.update(b, completed=2, description="verify: 2 done")  # within 30 s of its last line: held back
    lines = [line.split("] ", 1)[1] for line in out.getvalue().splitlines()]
    assert lines == ["sweep toy: 1 done (10 %)", "sweep toy: 6 done (60 %)", "sweep toy: 10 done (100 %)",
                     "verify: 1 done (33 %)", "verify: 2 done (67 %)"]  # the last state when the command ends
    assert isinstance(progress_bars(io.StringIO()), ProgressLines)  # not a terminal
