"""The command back end: any program that reads a run's parameters as JSON and prints the test's
value as JSON is a lab test (``engine: {kind: command, command: [...], version: "..."}``).

This is how Yade, EDEM's batch mode, a LIGGGHTS script of your own or a lab robot's driver is
plugged in: sweeps, the store, surrogates, search, the loop and the reports work on it unchanged.

The protocol (version 1)
------------------------
The program is started in the config file's folder (so a relative script path in the command
means the same as a relative path in the config) with

- on **standard input**, and in the file ``input.json`` of the run's work folder (its path is the
  environment variable ``SURROGATE_CAL_INPUT`` and replaces ``{input}`` in the command; ``{out}``
  and ``SURROGATE_CAL_OUT`` are the work folder, where the program may write files), one JSON
  object::

      {"protocol": 1, "experiment": "repose", "quantity": "angle_of_repose", "unit": "deg",
       "seed": 3, "preset": "fast",
       "parameters": {"soil_soil.static_friction": 0.52, ...},   # every parameter's value in this run
       "ranges": {"soil_soil.static_friction": [0.3, 0.7], ...}, # the config's calibration ranges
       "settings": {...},        # the test's own section of the resolved config (apparatus, procedure)
       "config": {...},          # the resolved shared sections (materials, interactions, templates, ...)
       "out": "/path/to/work/folder"}

- it prints, as the **last non-empty line of standard output**, one JSON object with the value
  under ``value`` (or the test's quantity name, e.g. ``angle_of_repose``), a number; optional
  ``details`` (an object, kept in the result), ``warnings`` (a list of texts) and
  ``censored_above`` (the read-out was not reached and the quantity lies above this number; then
  ``value`` is null). Earlier lines (a log) are ignored;
- exit status 0. Another status, no JSON object, a value that is not a finite number, or a run past
  ``engine.timeout_s`` (or the calibration's ``max_run_seconds``) is a failed run, stored with the
  program's message (the last lines of its standard error).

The store key of a run is the config hash, which covers the ``engine`` section: the command and
its ``version`` string. Change the version whenever the program's results change.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import shutil
import subprocess
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from core.errors import ConfigError, RunTimeLimitError, SimulationError

PROTOCOL = 1
TAIL_LINES = 12


@contextmanager
def work_folder(folder: Path | None, spec, prefix: str):
    """The folder a run works in: ``folder`` (kept), or a temporary one, removed afterwards unless
    ``engine.keep_files``. Yields (path, kept)."""
    kept = folder is not None or spec.keep_files
    work = Path(folder) if folder is not None else Path(tempfile.mkdtemp(prefix=prefix))
    work.mkdir(parents=True, exist_ok=True)
    try:
        yield work, kept
    finally:
        if not kept:
            shutil.rmtree(work, ignore_errors=True)


def command_input(exp, cfg, seed: int, work: Path) -> dict:
    """The JSON object a command reads (module docstring)."""
    from experiments.registry import _json_safe

    return _json_safe({
        "protocol": PROTOCOL, "experiment": exp.name, "quantity": exp.quantity, "unit": exp.unit,
        "seed": int(seed), "preset": cfg.preset, "parameters": cfg.parameters(),
        "ranges": {n: [r.low, r.high] for n, r in cfg.common.parameters.items()},
        "settings": cfg.data["experiments"][exp.name], "config": cfg.shared_data(), "out": str(work),
    })


def command_argv(command, input_path: Path, work: Path) -> list[str]:
    """The program and its arguments, ``{input}`` and ``{out}`` replaced."""
    argv = shlex.split(command) if isinstance(command, str) else [str(a) for a in command]
    return [a.replace("{input}", str(input_path)).replace("{out}", str(work)) for a in argv]


def time_limit(spec) -> tuple[float | None, str]:
    """The tighter of ``engine.timeout_s`` and the run's deadline (`dem.deadline`): (seconds or
    None, the setting that sets it)."""
    from dem.deadline import remaining

    limit, setting = (spec.timeout_s, "engine.timeout_s") if spec.timeout_s is not None else (None, "")
    left = remaining()
    if left is not None and (limit is None or left[0] < limit):
        limit, setting = left
    return limit, setting


def run_process(argv: list[str], cwd: Path, stdin: str | None, spec, what: str, env=None) -> tuple[int, str, str]:
    """Run ``argv`` in its own process group within the run's time limit (`time_limit`); returns
    (exit status, stdout, stderr). Past the limit the whole group is killed (a wrapper's children
    and mpirun's ranks too) and RunTimeLimitError names the limit's setting."""
    import signal

    limit, setting = time_limit(spec)
    t0 = time.monotonic()
    try:
        proc = subprocess.Popen(argv, cwd=cwd, env=env, stdin=subprocess.PIPE if stdin is not None else None,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, encoding="utf-8",
                                errors="replace", start_new_session=True)
    except FileNotFoundError:
        raise ConfigError(f"engine: the program {argv[0]!r} of {what} was not found (looked in {cwd} and on PATH); "
                          f"allowed: an executable or a program on PATH; fix: correct engine.command, "
                          f"engine.executable or engine.mpirun") from None
    except PermissionError:
        raise ConfigError(f"engine: {argv[0]!r} cannot be executed (permission denied); fix: make it executable "
                          f"(chmod +x) or start it through its interpreter, e.g. [python, {argv[0]}]") from None
    try:
        out, err = proc.communicate(stdin, timeout=limit)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.communicate()
        raise RunTimeLimitError(f"{what} ({shlex.join(argv)}) was stopped after {time.monotonic() - t0:.1f} s of "
                                f"wall time: the run reached its limit ({setting}); fix: raise {setting}, or make "
                                "the run cheaper") from None
    return proc.returncode, out, err


def parse_output(stdout: str, exp, argv: list[str]) -> dict:
    """The JSON object of the last non-empty line of ``stdout``; SimulationError saying what was
    printed instead."""
    lines = [ln for ln in stdout.splitlines() if ln.strip()]
    if not lines:
        raise SimulationError(f"engine.command {shlex.join(argv)!r} printed nothing; allowed: a JSON object such as "
                              f'{{"value": 31.2}} as its last line; fix: print the test\'s value as JSON')
    try:
        obj = json.loads(lines[-1])
    except json.JSONDecodeError as exc:
        raise SimulationError(f"engine.command {shlex.join(argv)!r}: its last line is not JSON ({exc.msg}): "
                              f"{lines[-1][:200]!r}; allowed: one JSON object such as {{\"value\": 31.2}} as the last "
                              "line (a log before it is fine)") from None
    if not isinstance(obj, dict):
        raise SimulationError(f"engine.command {shlex.join(argv)!r}: its last line is {type(obj).__name__} JSON, "
                              f"not an object: {lines[-1][:200]!r}; allowed: {{\"value\": 31.2}}")
    return obj


def read_value(obj: dict, exp, argv: list[str]) -> tuple[float, float | None]:
    """(value, censored_above) from the program's JSON object."""
    names = ["value", exp.quantity, *getattr(exp, "quantity_aliases", ())]
    key = next((k for k in names if k in obj), None)
    censored = obj.get("censored_above")
    if censored is not None and not (isinstance(censored, (int, float)) and math.isfinite(censored)):
        raise SimulationError(f"engine.command {shlex.join(argv)!r}: censored_above {censored!r} is not a finite number")
    if key is None:
        raise SimulationError(f"engine.command {shlex.join(argv)!r} printed {json.dumps(obj)[:200]} without the value; "
                              f"allowed keys: {', '.join(names)}; fix: print e.g. {{\"value\": 31.2}}")
    v = obj[key]
    if v is None and censored is not None:
        return math.nan, float(censored)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SimulationError(f"engine.command {shlex.join(argv)!r}: {key} = {v!r} is not a finite number "
                              f"(a test that cannot be read should exit with a non-zero status and say why on "
                              "standard error; one whose read-out lies above a bound prints value null and "
                              "censored_above)")
    return float(v), None if censored is None else float(censored)


def _tail(text: str) -> str:
    lines = [ln for ln in (text or "").splitlines() if ln.strip()]
    return "\n".join(lines[-TAIL_LINES:])


def run_command(exp, cfg, seed: int, out: Path | None, progress=None):
    """One run of ``exp`` by the configured command; returns its `ExperimentResult` (written to
    ``out/result.json`` when ``out`` is given)."""
    from experiments.setup import finish

    spec = cfg.common.engine
    t0 = time.perf_counter()
    with work_folder(out, spec, f"surrogate-cal-{exp.name}-") as (work, kept):
        payload = command_input(exp, cfg, seed, work)
        inp = work / "input.json"
        inp.write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
        argv = command_argv(spec.command, inp, work)
        cwd = Path(cfg.source).parent if cfg.source and cfg.source != "config" else Path.cwd()
        env = {**os.environ, "SURROGATE_CAL_INPUT": str(inp), "SURROGATE_CAL_OUT": str(work)}
        if progress is not None:
            progress("command", 0.0, shlex.join(argv)[:60])
        code, stdout, stderr = run_process(argv, cwd, json.dumps(payload), spec, "engine.command", env)
        if code != 0:
            raise SimulationError(f"engine.command {shlex.join(argv)!r} failed with exit status {code}: "
                                  f"{_tail(stderr) or _tail(stdout) or '(no message)'}")
        obj = parse_output(stdout, exp, argv)
        value, censored = read_value(obj, exp, argv)
        details = obj.get("details") if isinstance(obj.get("details"), dict) else {}
        warnings = [str(w) for w in obj.get("warnings") or []] if isinstance(obj.get("warnings"), list) else []
        details["engine"] = {"kind": "command", "command": argv, "version": spec.version, "cwd": str(cwd),
                             "stderr_tail": _tail(stderr), "work": str(work) if kept else None}
        if progress is not None:
            progress("command", 1.0, f"value {value:g}")
        files = {"input_json": str(inp)} if out is not None else {}
        return finish(exp, cfg, seed, t0, value, None, details, list(cfg.warnings) + warnings, files, out,
                      censored_above=censored)
