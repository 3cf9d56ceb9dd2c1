"""The command back end (experiments.engines.command): any program that reads a run's parameters
as JSON and prints the test's value is a lab test, and the calibration chain runs on it unchanged."""

import json
import sys
import textwrap

import pytest

from core.errors import ConfigError, RunTimeLimitError, SimulationError
from experiments.run import run_experiment
from helpers.configs import toy_pipeline_config
from surrogate_cal.chain.pipeline import run_pipeline
from surrogate_cal.runs.store import ResultsStore
from surrogate_cal.study import Study

# A stand-in for someone else's simulator: the analytic test's response (coded units from the
# ranges it is given) with its own seeded noise; a mode argument makes it misbehave.
SCRIPT = textwrap.dedent('''
    import json, random, sys, time
    job = json.load(sys.stdin)
    mode = sys.argv[1] if len(sys.argv) > 1 else "ok"
    assert json.load(open(sys.argv[2])) == job if len(sys.argv) > 2 else True
    s, p, r = job["settings"], job["parameters"], job["ranges"]
    x = {n: 2 * (p[n] - lo) / (hi - lo) - 1 for n, (lo, hi) in r.items()}
    y = s["intercept"] + sum(c * x[n] for n, c in s.get("linear", {}).items())
    y += sum(c * x[n] ** 2 for n, c in s.get("quadratic", {}).items())
    y += random.Random(job["seed"] * 7919 + round(p["soil_soil.static_friction"] * 1e6)).gauss(0, s["noise_sd"])
    print("a log line the back end ignores")
    if mode == "fail":
        print("the solver diverged at step 1234", file=sys.stderr); sys.exit(3)
    if mode == "nojson":
        print("value = 31.2"); sys.exit(0)
    if mode == "novalue":
        print(json.dumps({"angle": None})); sys.exit(0)
    if mode == "sleep":
        time.sleep(30)
    if mode == "censor":
        print(json.dumps({"value": None, "censored_above": 45.0})); sys.exit(0)
    print(json.dumps({"value": y, "details": {"x": x}, "warnings": ["from the script"]}))
''')


@pytest.fixture
def script(tmp_path):
    path = tmp_path / "external_test.py"
    path.write_text(SCRIPT)
    return path


def command_raw(script, *args, version="v1", **engine):
    raw, truth = toy_pipeline_config()
    raw["engine"] = {"kind": "command", "command": [sys.executable, str(script), *args], "version": version, **engine}
    return raw, truth


def test_a_run_by_command_reads_its_value_details_and_warnings(script, tmp_path):
    raw, _ = command_raw(script, "ok", "{input}")
    res = run_experiment(raw, "analytic", None, [("soil_soil.static_friction", 0.6)], seed=2, out=tmp_path / "run")
    x = 2 * (0.6 - 0.3) / 0.4 - 1
    assert res.value == pytest.approx(30.0 + 6.0 * x - 0.8 * x * x, abs=1.0)  # noise sd 0.2
    assert res.details["x"]["soil_soil.static_friction"] == pytest.approx(x)
    assert "from the script" in res.warnings
    assert res.details["engine"]["version"] == "v1" and res.details["engine"]["kind"] == "command"
    job = json.loads((tmp_path / "run" / "input.json").read_text())
    assert job["protocol"] == 1 and job["seed"] == 2 and job["experiment"] == "analytic"
    assert job["parameters"]["soil_soil.static_friction"] == 0.6 and job["ranges"]["soil_soil.static_friction"] == [0.3, 0.7]
    assert (tmp_path / "run" / "result.json").is_file()
    # the same seed repeats; the version string is part of the run's key
    again = run_experiment(raw, "analytic", None, [("soil_soil.static_friction", 0.6)], seed=2)
    assert again.value == res.value and again.config_hash == res.config_hash
    other, _ = command_raw(script, "ok", "{input}", version="v2")
    assert run_experiment(other, "analytic", None, [("soil_soil.static_friction", 0.6)], seed=2).config_hash != res.config_hash
    # how a run is started is not part of its key
    same, _ = command_raw(script, "ok", "{input}", keep_files=True, timeout_s=100.0)
    assert run_experiment(same, "analytic", None, [("soil_soil.static_friction", 0.6)], seed=2,
                          out=tmp_path / "kept").config_hash == res.config_hash


@pytest.mark.parametrize("mode, error, words", [
    ("fail", SimulationError, ["exit status 3", "diverged at step 1234"]),
    ("nojson", SimulationError, ["not JSON", "value = 31.2"]),
    ("novalue", SimulationError, ["without the value", "allowed keys: value"]),
])
def test_a_misbehaving_program_is_a_failed_run_that_says_why(script, mode, error, words):
    raw, _ = command_raw(script, mode)
    with pytest.raises(error) as exc:
        run_experiment(raw, "analytic", None, [], seed=1)
    for w in words:
        assert w in str(exc.value)


def test_a_hung_program_is_stopped_at_its_limit(script):
    raw, _ = command_raw(script, "sleep", timeout_s=1.0)
    with pytest.raises(RunTimeLimitError, match="engine.timeout_s"):
        run_experiment(raw, "analytic", None, [], seed=1)


def test_a_censored_value_and_bad_settings(script, tmp_path):
    raw, _ = command_raw(script, "censor")
    res = run_experiment(raw, "analytic", None, [], seed=1)
    assert res.censored_above == 45.0 and res.value != res.value  # NaN
    raw, _ = command_raw(tmp_path / "no_such_program", version="v1")
    raw["engine"]["command"] = [str(tmp_path / "no_such_program")]
    with pytest.raises(ConfigError, match="the program .* of engine.command was not found"):
        run_experiment(raw, "analytic", None, [], seed=1)
    raw["engine"] = {"kind": "command", "command": ["x"]}
    with pytest.raises(ConfigError, match="engine.version"):
        run_experiment(raw, "analytic", None, [], seed=1)
    raw["engine"] = {"kind": "dem", "version": "v1"}
    with pytest.raises(ConfigError, match="belong to kind command"):
        run_experiment(raw, "analytic", None, [], seed=1)


def test_the_calibration_chain_runs_unchanged_on_a_command(script, tmp_path):
    raw, static_truth = command_raw(script)
    res = run_pipeline(Study(raw, None, tmp_path), workers=1, starts=20, trials=60)
    assert res["sweep"]["failed"] == 0 and res["sweep"]["ran"] == 20
    assert res["parameters"]["soil_soil.static_friction"] == pytest.approx(static_truth, abs=0.05)
    assert res["targets"]["toy"]["decision"] == "met"
    rows = ResultsStore(tmp_path / "results.sqlite").rows(status="done")
    assert rows and all(r["result"]["details"]["engine"]["kind"] == "command" for r in rows)
    again = run_pipeline(Study(raw, None, tmp_path), workers=1, starts=20, trials=60)
    assert again["sweep"]["ran"] == 0 and again["parameters"] == res["parameters"]


def test_the_engine_flag_of_the_calibration_commands_sets_the_configs_engine(script, tmp_path, capsys):
    import yaml

    from surrogate_cal.cli import main

    raw, _ = command_raw(script)
    raw.pop("_source", None)
    engine = raw.pop("engine")
    cfg = tmp_path / "cmd.yaml"
    cfg.write_text(yaml.safe_dump({**raw, "engine": {**engine, "kind": "dem"}}))
    # --engine command turns the config's dem engine into its command: the runs are the script's
    assert main(["sweep", str(cfg), "--engine", "command", "--out", str(tmp_path / "o"), "--workers", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["failed"] == 0
    rows = ResultsStore(tmp_path / "o" / "results.sqlite").rows(status="done")
    assert len(rows) == 20 and all(r["result"]["details"]["engine"]["kind"] == "command" for r in rows)
