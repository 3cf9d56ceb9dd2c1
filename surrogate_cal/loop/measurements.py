"""The measurements table: lab readings the calibrated DEM model is compared with.

One CSV file holds every measurement, of every test, at every condition it was measured at. The
loader (`load_measurements`) checks the whole file against the registered tests and a config and
returns one frozen `Measurement` per row; `condition_sets` lists the distinct DEM set-ups (test and
conditions) those rows need; `write_measurements` writes the same format (e.g. synthetic data).

Format
------
A comma-separated file, UTF-8 (an Excel byte-order mark is accepted), with a header line. Blank
lines and lines starting with ``#`` (comments: source, date, operator, ...) are skipped; line
numbers in messages are the file's own lines, 1-based (the header is line 1 unless comment lines
precede it).

Required columns:

``test``
    a registered virtual test (`experiments.registry.experiment_names`), e.g. ``repose``, ``sliding``.
``quantity``
    what the test measures, the test's ``quantity``: ``angle_of_repose`` (repose; also written
    ``angle``, ``angle_deg``, ``repose_angle``), ``sliding_angle`` (sliding; ``angle``,
    ``angle_deg``), ``draft_force`` (draft; ``force``, ``force_n``, ``draft``), ``response``
    (analytic). A test declares these other names (``quantity_aliases``); the row keeps the
    test's own name.
``value``
    the mean of the repeat readings, in the quantity's unit (the test's ``unit``: degrees for the
    two angles).
``std``
    the standard deviation of the ``n`` repeat readings (same unit, >= 0).
``n``
    the number of repeat readings (a whole number >= 1; ``3`` or ``3.0``).

Optional column:

``role``
    ``calibrate`` (the default, also for an empty cell) or ``validate`` (held out: compared with the
    calibrated model, not fitted).

Every other column is a *condition* of the measurement, a setting of the row's test:

- a dotted setting path of that test's config section, ``experiments.<test>.<setting>``, in the
  config's own units (SI: m, kg, s; degrees where the key ends in ``_deg``/``_deg_s``), e.g.
  ``experiments.repose.sample.mass`` (kg) or ``experiments.sliding.tilt.speed_deg_s``; the cell is
  read as YAML like ``--set`` (a number, ``[0.3, 0.3]``, ``median``, ``null``);
- or a short alias with its unit (declared by each lab test, `experiments.registry.condition_aliases`;
  `experiments.conditions` resolves them, `alias_help` prints the table), converted on reading:

  - ``mass_g``: sample mass, g -> kg; repose: ``experiments.repose.sample.mass``, sliding:
    ``experiments.sliding.sample.mass``;
  - ``outlet_diameter_mm``: funnel outlet diameter, mm -> m; repose:
    ``experiments.repose.funnel.outlet_diameter``;
  - ``base_radius_mm``: radius of the base the pile forms on, mm -> m; repose:
    ``experiments.repose.base.radius``;
  - ``tilt_speed_deg_s``: plate tilt speed, deg/s (as in the config); sliding:
    ``experiments.sliding.tilt.speed_deg_s``;
  - ``speed_kmh``: tool speed of a draft test, km/h; draft: ``experiments.draft.speed_kmh``.

  Conversions are exact in decimal (``200`` g gives the same 0.2 kg as writing ``0.2`` in the
  dotted-path column, so both name the same DEM set-up).

  An alias is valid on a row only where its test has that setting in its ``Settings`` schema
  (``base_radius_mm`` switches the repose test to the fixed-base method). The same aliases work in
  ``surrogate-cal experiment TEST --set`` (``--set speed_kmh=6``).

A column ``setting:<dotted path>`` (e.g. ``setting:experiments.repose.settle.max_time``) is checked
as a condition and sets up the row's DEM runs, but is a *setting*, not a condition: an apparatus
choice the lab made per row, which trends, plots and signatures are not read against
(`Measurement.settings`).

An empty condition cell means "the config's value" (after its preset), so one table can mix tests
with different conditions. A given cell is a condition of that row: it is applied *after* the
preset, as a ``--set`` override would be, so it pins the set-up the lab used whatever preset runs
(even where it equals the config's value). A condition of another test (``experiments.sliding...``
on a repose row), a shared setting (``materials...``) or a calibration parameter
(``soil_soil.static_friction``) is not a condition and is an error. Two rows with the same test,
quantity and conditions are two measurements (e.g. two series); both are kept.

Example::

    # example only, not measured data (a comment line: source, date, operator, ...)
    test,quantity,value,std,n,role,mass_g,outlet_diameter_mm,experiments.sliding.tilt.speed_deg_s
    repose,angle_of_repose,32.4,1.1,4,,200,50,
    repose,angle_of_repose,31.2,0.9,4,,100,50,
    sliding,sliding_angle,15.3,0.4,5,,100,,2.0
    sliding,sliding_angle,15.9,0.5,5,validate,50,,

Uncertainty
-----------
``std`` is the spread of single readings; the uncertainty of the row's mean is ``std / sqrt(n)``.
A floor covers single readings and unrealistically small spreads; it bounds the *final*
uncertainty of the mean::

    sigma = max(std / sqrt(n), std_floor, rel_std_floor * |value|)

(`load_measurements` arguments, in the quantity's unit and as a fraction). Both ``std`` (as given)
and ``sigma`` are stored. A row whose ``sigma`` is 0 (std 0 and no floor) is an error: it would get
an infinite weight.

Checks
------
`load_measurements` reads the whole file and raises one `ConfigError` listing every problem, each
as ``FILE:LINE: column COLUMN: problem (got VALUE); allowed: ...; fix: ...``: an empty file or one
without rows; a missing required column (named) or a column given twice; a row with more cells
than the header; an unknown test (with "did you mean") or a test the config has no section for; a
quantity the test does not measure; a missing or non-numeric ``value``, ``std`` or ``n``; a negative
``std``; ``n`` below 1 or not whole; an unknown ``role``; a non-empty condition cell whose column is
not a condition of the row's test (aliases valid for the test and "any dotted setting of
experiments.<test>" are listed), an alias or a path the test's ``Settings`` do not have, a value
the config machinery rejects (each condition is applied as an override to the config and resolved
for the row's test with `experiments.config.resolve`; its message becomes the row's), the same
setting given twice on a row (alias and path), a combination of a row's conditions that does not
resolve (e.g. an outlet wider than the funnel's top), and a zero uncertainty.
"""

from __future__ import annotations

import csv
import difflib
import math
import numbers
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml
from pydantic import BaseModel

from core.errors import ConfigError
from core.validation import read_text
from experiments.config import parameter_names, resolve
from experiments.conditions import alias_status, aliases_for, has_setting, setting_paths
from experiments.registry import condition_aliases, experiment_names, get_experiment, quantity_of

REQUIRED = ("test", "quantity", "value", "std", "n")
SETTING = "setting:"  # a column "setting:<dotted path>" sets up the row's runs without being a condition
ROLES = ("calibrate", "validate")
DEFAULT_ROLE = "calibrate"


@dataclass(frozen=True)
class Measurement:
    """One row of the measurements table.

    ``conditions`` are (dotted setting path, value in the config's units) pairs sorted by path,
    aliases already converted: what the lab varied, and what trends, plots and signatures are read
    against. ``settings`` (from ``setting:`` columns) set up the row's runs as well but are not
    conditions (e.g. a settling time the lab chose per row). Both are the overrides of the row's DEM
    run. ``std`` is the spread of the ``n`` readings as given; ``sigma`` is the uncertainty of
    ``value`` (the mean) used for weighting, floors applied (see the module docstring)."""

    line: int
    test: str
    quantity: str
    conditions: tuple[tuple[str, Any], ...]
    value: float
    std: float
    n: int
    sigma: float
    role: str = DEFAULT_ROLE
    unit: str = ""
    source: str = field(default="", compare=False)
    settings: tuple[tuple[str, Any], ...] = ()

    @property
    def key(self) -> tuple[str, tuple[tuple[str, Any], ...]]:
        """(test, its overrides): the DEM set-up this measurement needs."""
        return (self.test, self.overrides)

    @property
    def overrides(self) -> tuple[tuple[str, Any], ...]:
        """The conditions and settings as `experiments.config.resolve` overrides (apply after the
        preset), sorted by path."""
        return tuple(sorted(self.conditions + self.settings)) if self.settings else self.conditions


def _condition_names(test: str) -> str:
    al = aliases_for(test)
    return (", ".join(al) + ", " if al else "") + f"or any dotted setting of experiments.{test}"


# --------------------------------------------------------------------------------------------------
# Cells
# --------------------------------------------------------------------------------------------------


class _Problems:
    def __init__(self, source: str):
        self.source = source
        self.items: list[tuple[int, str]] = []

    def add(self, line: int, column: str | None, problem: str, got: Any = None, allowed: str = "",
            fix: str = "") -> None:
        text = f"{self.source}:{line}: "
        if column is not None:
            text += f"column {column}: "
        text += problem
        if got is not None:
            text += f" (got {got!r})"
        if allowed:
            text += f"; allowed: {allowed}"
        if fix:
            text += f"; fix: {fix}"
        self.items.append((line, text))

    def raise_if_any(self) -> None:
        if self.items:
            lines = [t for _, t in sorted(self.items, key=lambda x: x[0])]
            raise ConfigError(
                f"measurements file {self.source}: {len(lines)} problem(s):\n" + "\n".join(f"  - {t}" for t in lines)
            )


def _number(text: str) -> float | None:
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _parse_setting(text: str) -> Any:
    """A condition cell for a dotted path, read like ``--set`` (YAML, then a number if possible)."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    if isinstance(value, str):
        v = _number(value)
        if v is not None:
            value = v
    return value


def _hashable(value: Any) -> Any:
    if isinstance(value, BaseModel):
        value = value.model_dump()
    if isinstance(value, (list, tuple)):
        return tuple(_hashable(v) for v in value)
    if isinstance(value, Mapping):
        return tuple(sorted((str(k), _hashable(v)) for k, v in value.items()))
    return value


def _setting_of(settings: Any, parts: list[str]) -> Any:
    node = settings
    for p in parts:
        node = node[p] if isinstance(node, Mapping) else getattr(node, p)
    return node


def _compact(message: str, source: str) -> str:
    """A resolve ConfigError as one line: the config source and the "N problem(s)" list folded in."""
    text = message
    if source and text.startswith(source + ": "):
        text = text[len(source) + 2:]
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if len(lines) > 1:
        m = re.match(r"^(.*?):\s*\d+ problem(?:s|\(s\))?:$", lines[0])
        if m:
            head = m.group(1)
            items = []
            for ln in lines[1:]:
                ln = ln[2:] if ln.startswith("- ") else ln
                items.append(f"{head}.{ln}" if head.startswith("experiments.") else f"{head}: {ln}")
            return "; ".join(items)
    return " ".join(lines)


def _fmt_cell(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt_cell(v) for v in value) + "]"
    return str(value)


# --------------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------------


class _Checker:
    """Condition checks against one config (resolve results cached per test and override set)."""

    def __init__(self, raw: Mapping, preset: str | None):
        self.raw = raw
        self.preset = preset
        self.source = str(raw.get("_source", "config"))
        self._cache: dict[Any, tuple[Any, str]] = {}

    def resolve(self, test: str, overrides: tuple[tuple[str, Any], ...]) -> tuple[Any, str]:
        """(settings, "") or (None, compact error message)."""
        key = (test, tuple((p, _hashable(v)) for p, v in overrides))
        if key not in self._cache:
            try:
                cfg = resolve(self.raw, test, self.preset, overrides, get_experiment(test).Settings)
                self._cache[key] = (cfg.settings, "")
            except ConfigError as exc:
                self._cache[key] = (None, _compact(str(exc), self.source))
        return self._cache[key]


def _read_rows(path: Path, problems: _Problems) -> tuple[int, list[str], list[tuple[int, list[str]]]]:
    text = read_text(path, "measurements", encoding="utf-8-sig", fix="save it as UTF-8 CSV")
    reader = csv.reader(text.splitlines(keepends=True))
    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    for cells in reader:
        line = reader.line_num
        if not cells or all(not c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in cells]
        if header is None:
            header, header_line = cells, line
        else:
            rows.append((line, cells))
    if header is None:
        raise ConfigError(
            f"measurements file {path}: the file is empty; allowed: a CSV header "
            f"{','.join(REQUIRED)}[,role][,condition columns] and one row per measurement; "
            f"fix: add the header and the rows (see surrogate_cal.loop.measurements)"
        )
    return header_line, header, rows


def load_measurements(path: str | os.PathLike, raw: Mapping, std_floor: float = 0.0, rel_std_floor: float = 0.0,
                      preset: Optional[str] = None) -> list[Measurement]:
    """Read and check a measurements CSV (format in the module docstring) against the registered
    tests and the raw config ``raw`` (`experiments.config.load_config`; conditions are checked as
    overrides after ``preset``, None = the config's default preset).

    ``sigma = max(std / sqrt(n), std_floor, rel_std_floor * |value|)`` for each row. Raises one
    ConfigError listing every problem in the file."""
    for name, v in (("std_floor", std_floor), ("rel_std_floor", rel_std_floor)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ConfigError(f"{name}: must be a finite number >= 0 (got {v!r}); fix: e.g. {name}=0.0")
    p = Path(path).expanduser().absolute()
    problems = _Problems(str(p))
    header_line, header, rows = _read_rows(p, problems)
    aliases = condition_aliases()

    # ---- header
    seen: dict[str, int] = {}
    for i, col in enumerate(header):
        if not col:
            problems.add(header_line, f"#{i + 1}", "a column without a name", fix="name it or delete the column")
        elif col in seen:
            problems.add(header_line, col, f"given twice (columns {seen[col] + 1} and {i + 1})",
                         fix="keep one of the two columns")
        else:
            seen[col] = i
    missing = [c for c in REQUIRED if c not in seen]
    if missing:
        hints = []
        for m in missing:
            close = difflib.get_close_matches(m, [c for c in header if c not in REQUIRED], n=1, cutoff=0.6)
            close = close or [c for c in header if c.lower() == m]
            if close:
                hints.append(f"{close[0]!r} -> {m!r}")
        semi = len(header) == 1 and ";" in header[0]
        problems.add(
            header_line, None,
            f"missing required column(s): {', '.join(missing)}",
            got=",".join(header), allowed=f"required {', '.join(REQUIRED)}; optional role; other columns are conditions",
            fix=("separate the columns with commas, not semicolons" if semi else
                 f"add the column(s) to the header{' (rename ' + ', '.join(hints) + ')' if hints else ''}"),
        )
        problems.raise_if_any()
    if not rows:
        problems.add(header_line, None, "the file has a header but no measurements",
                     fix="add one row per measurement below the header")
    problems.raise_if_any()

    index = {c: i for c, i in seen.items()}
    conditions_cols = [c for c in seen if c not in REQUIRED and c != "role"]
    checker = _Checker(raw, preset)
    tests = experiment_names()
    base_failed: dict[str, tuple[str, list[int]]] = {}
    params = set(parameter_names(raw))
    out: list[Measurement] = []

    for line, cells in rows:
        if len(cells) > len(header):
            problems.add(line, None, f"{len(cells)} cells but the header has {len(header)} columns",
                         got=",".join(cells),
                         fix="remove the extra cells; quote a cell that contains a comma (a decimal comma "
                             "must be a point)")
            continue
        cells = cells + [""] * (len(header) - len(cells))
        cell = {c: cells[i] for c, i in index.items()}
        ok = True

        # test and quantity
        test = cell["test"]
        test_ok = False
        if not test:
            problems.add(line, "test", "missing", allowed=", ".join(tests), fix="name the test of this row")
            ok = False
        elif test not in tests:
            close = difflib.get_close_matches(test, tests, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            problems.add(line, "test", "not a registered test", got=test, allowed=", ".join(tests),
                         fix=f"{hint}correct the test name")
            ok = False
        else:
            base, err = checker.resolve(test, ())
            if base is None:
                entry = base_failed.setdefault(test, (err, []))
                entry[1].append(line)
                ok = False
            else:
                test_ok = True
        quantity = cell["quantity"]
        unit = ""
        if test_ok or (test in tests):
            exp = get_experiment(test)
            quantities = {exp.quantity: exp.unit}
            unit = exp.unit
            named = getattr(exp, "quantity_aliases", ())
            allowed_q = ", ".join(f"{q} ({u})" for q, u in quantities.items()) + \
                (f" (also written {', '.join(named)})" if named else "")
            quantity = quantity_of(test, quantity) or quantity  # an alias reads as the quantity it names
            if not quantity:
                problems.add(line, "quantity", "missing", allowed=f"for {test}: {allowed_q}",
                             fix=f"write {exp.quantity}")
                ok = False
            elif quantity not in quantities:
                close = difflib.get_close_matches(quantity, list(quantities), n=1, cutoff=0.4)
                hint = f"did you mean {close[0]!r}? " if close else ""
                owner = [t for t in tests if get_experiment(t).quantity == quantity]
                if owner:
                    hint += f"{quantity} is measured by the {', '.join(owner)} test; "
                problems.add(line, "quantity", f"not a quantity the {test} test measures", got=quantity,
                             allowed=f"for {test}: {allowed_q}", fix=f"{hint}correct the quantity or the test")
                ok = False

        # value, std, n
        nums: dict[str, float] = {}
        for col in ("value", "std", "n"):
            text = cell[col]
            if not text:
                what = {"value": "the mean reading", "std": "the standard deviation of the readings (0 if one)",
                        "n": "the number of readings"}[col]
                problems.add(line, col, "missing", allowed="a number", fix=f"give {what}")
                ok = False
                continue
            v = _number(text)
            if v is None:
                problems.add(line, col, "not a number", got=text, allowed="a finite number (decimal point)",
                             fix="write a number, e.g. 32.5")
                ok = False
                continue
            nums[col] = v
        if "std" in nums and nums["std"] < 0:
            problems.add(line, "std", "negative", got=cell["std"], allowed="std >= 0",
                         fix="give the standard deviation (>= 0) of the repeat readings")
            ok = False
        if "n" in nums and (not float(nums["n"]).is_integer() or nums["n"] < 1):
            problems.add(line, "n", "must be a whole number >= 1", got=cell["n"], allowed="1, 2, 3, ...",
                         fix="give the number of repeat readings averaged in value")
            ok = False

        # role
        role_text = cell.get("role", "")
        role = role_text.lower() if role_text else DEFAULT_ROLE
        if role not in ROLES:
            close = difflib.get_close_matches(role, ROLES, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            problems.add(line, "role", "unknown role", got=role_text,
                         allowed=f"{', '.join(ROLES)} (empty = {DEFAULT_ROLE})", fix=f"{hint}correct the role")
            ok = False

        # conditions (and settings: a "setting:" column is checked as a condition, kept apart)
        conds: dict[str, Any] = {}
        by_col: dict[str, str] = {}
        setting_paths_of_row: set[str] = set()
        for column in conditions_cols:
            text = cell[column]
            if not text:
                continue
            if not test_ok:
                continue  # the test is unknown: its conditions cannot be checked
            col = column[len(SETTING):] if column.startswith(SETTING) else column
            names = _condition_names(test)
            if col in aliases:
                cpath, why = alias_status(col, test)
                if cpath is None:
                    problems.add(line, column, f"not a condition of {test} rows: {why}", got=text,
                                 allowed=f"conditions of {test}: {names}",
                                 fix=f"leave the cell empty on {test} rows")
                    ok = False
                    continue
                try:
                    value: Any = float(Decimal(text) * Decimal(repr(aliases[col].factor)))
                except (InvalidOperation, ValueError):
                    value = None
                if value is None or not math.isfinite(value):
                    problems.add(line, column, "not a number", got=text, allowed=f"a number in {aliases[col].unit.split(' ')[0]}",
                                 fix="write a number, e.g. 200")
                    ok = False
                    continue
            else:
                cpath = col
                prefix = f"experiments.{test}."
                if not col.startswith(prefix):
                    other = col.split(".")
                    if len(other) > 2 and other[0] == "experiments" and other[1] != test and other[1] in tests:
                        why = f"a setting of the {other[1]} test, not of {test}"
                        fix = f"leave it empty on {test} rows"
                    elif col in params:
                        why = "a calibration parameter, not a measurement condition"
                        fix = "remove the column (the calibration sets the parameters)"
                    elif len(other) > 1 and other[0] != "experiments" and other[0] in raw:
                        why = f"a shared setting of the config, not a condition of the {test} test"
                        fix = f"set it in the config (or use experiments.{test}.<setting>)"
                    else:
                        close = difflib.get_close_matches(col, aliases_for(test) + setting_paths(test), n=1, cutoff=0.5)
                        why = "unknown condition"
                        fix = (f"did you mean {close[0]!r}? " if close else "") + "rename the column or leave it empty"
                    problems.add(line, column, f"not a condition of {test} rows: {why}", got=text,
                                 allowed=f"conditions of {test}: {names}", fix=fix)
                    ok = False
                    continue
                value = _parse_setting(text)
            if cpath in conds:
                problems.add(line, column, f"sets {cpath}, which column {by_col[cpath]} sets too on this row",
                             got=text, fix="leave one of the two cells empty")
                ok = False
                continue
            settings, err = checker.resolve(test, ((cpath, value),))
            if settings is None:
                sub = cpath.split(".")[2:]
                model = get_experiment(test).Settings
                if not has_setting(model, sub) and "did you mean" not in err.lower():
                    close = difflib.get_close_matches(cpath, setting_paths(test), n=1, cutoff=0.6)
                    if close:
                        err += f"; did you mean {close[0]!r}?"
                if not has_setting(model, sub):
                    err += f" (conditions of {test}: {names})"
                shown = f" -> {cpath} = {value!r}" if col in aliases else ""
                problems.add(line, column, f"{text!r}{shown} is rejected by the config's {test} test: {err}")
                ok = False
                continue
            try:
                value = _hashable(_setting_of(settings, cpath.split(".")[2:]))
            except (AttributeError, KeyError, TypeError):
                value = _hashable(value)
            conds[cpath] = value
            by_col[cpath] = column
            if column.startswith(SETTING):
                setting_paths_of_row.add(cpath)
        if ok and len(conds) > 1:
            settings, err = checker.resolve(test, tuple(sorted(conds.items())))
            if settings is None:
                problems.add(line, ", ".join(by_col.values()),
                             f"each condition is valid alone, but together they are rejected: {err}",
                             fix="correct one of these conditions")
                ok = False

        if not ok:
            continue
        value_f, std, n = nums["value"], nums["std"], int(nums["n"])
        sigma = max(std / math.sqrt(n), float(std_floor), float(rel_std_floor) * abs(value_f))
        if not sigma > 0:
            problems.add(line, "std", "the uncertainty of the mean is 0 (std 0 and no floor)", got=cell["std"],
                         allowed="std > 0, or std_floor / rel_std_floor > 0",
                         fix="give the readings' spread, or set a floor (std_floor, rel_std_floor)")
            continue
        out.append(Measurement(line=line, test=test, quantity=quantity,
                               conditions=tuple(sorted((k, v) for k, v in conds.items() if k not in setting_paths_of_row)),
                               settings=tuple(sorted((k, v) for k, v in conds.items() if k in setting_paths_of_row)),
                               value=value_f, std=std, n=n, sigma=sigma, role=role, unit=unit, source=str(p)))

    for test, (err, lines) in base_failed.items():
        shown = ", ".join(str(x) for x in lines[:10]) + (", ..." if len(lines) > 10 else "")
        problems.add(lines[0], "test",
                     f"the {test} test cannot be set up from this config (row(s) on line(s) {shown}): {err}",
                     got=test, allowed="tests with a section in the config: "
                     + ", ".join(t for t in tests if checker.resolve(t, ())[0] is not None),
                     fix=f"add an experiments.{test} section to the config, or drop these rows")
    problems.raise_if_any()
    return out


# --------------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------------


def condition_sets(measurements: Iterable[Measurement], role: str | None = None
                   ) -> list[tuple[str, tuple[tuple[str, Any], ...]]]:
    """The distinct (test, conditions) set-ups the DEM must run for these measurements (only those
    of ``role`` if given), in the order they first appear."""
    seen: dict[tuple, None] = {}
    for m in measurements:
        if role is None or m.role == role:
            seen.setdefault(m.key, None)
    return list(seen)


def to_frame(measurements: Iterable[Measurement]):
    """A pandas DataFrame, one row per measurement: line, test, quantity, unit, value, std, n, sigma,
    role, then one column per condition path (None where the config's value applies)."""
    import pandas as pd

    ms = list(measurements)
    paths: dict[str, None] = {}
    for m in ms:
        for pth, _ in m.conditions:
            paths.setdefault(pth, None)
        for pth, _ in m.settings:
            paths.setdefault(SETTING + pth, None)
    records = []
    for m in ms:
        rec = {"line": m.line, "test": m.test, "quantity": m.quantity, "unit": m.unit, "value": m.value,
               "std": m.std, "n": m.n, "sigma": m.sigma, "role": m.role}
        cd = dict(m.conditions) | {SETTING + k: v for k, v in m.settings}
        for pth in paths:
            rec[pth] = cd.get(pth)
        records.append(rec)
    cols = ["line", "test", "quantity", "unit", "value", "std", "n", "sigma", "role", *paths]
    return pd.DataFrame.from_records(records, columns=cols)


def write_measurements(path: str | os.PathLike, rows: Iterable[Mapping[str, Any] | Measurement],
                       comment: str | None = None) -> Path:
    """Write rows in the measurements CSV format (readable by `load_measurements`).

    Each row is a dict with ``test``, ``quantity``, ``value``, ``std``, ``n``, optionally ``role``
    (default calibrate) and any condition columns (aliases in their units, or dotted paths in the
    config's units), or a `Measurement` (its conditions become dotted-path columns). A missing or
    None condition is an empty cell (the config's value). ``comment`` (lines) is written first as
    ``#`` lines, e.g. how synthetic data were made. Returns the path."""
    dicts: list[dict[str, Any]] = []
    for i, r in enumerate(rows):
        if isinstance(r, Measurement):
            d = {"test": r.test, "quantity": r.quantity, "value": r.value, "std": r.std, "n": r.n, "role": r.role}
            d.update({k: ("null" if v is None else v) for k, v in r.conditions})
            d.update({SETTING + k: ("null" if v is None else v) for k, v in r.settings})
        elif isinstance(r, Mapping):
            d = dict(r)
        else:
            raise ConfigError(f"write_measurements: row {i}: expected a dict or a Measurement, got {type(r).__name__}")
        lacking = [c for c in REQUIRED if d.get(c) is None or d.get(c) == ""]
        if lacking:
            raise ConfigError(f"write_measurements: row {i}: missing {', '.join(lacking)}; allowed: a dict with "
                              f"{', '.join(REQUIRED)} (and optionally role and condition columns)")
        n = d["n"]
        if not float(n).is_integer():
            raise ConfigError(f"write_measurements: row {i}: n must be a whole number (got {n!r})")
        d["n"] = int(n)
        dicts.append(d)
    conds: dict[str, None] = {}
    for d in dicts:
        for k in d:
            if k not in REQUIRED and k != "role":
                conds.setdefault(str(k), None)
    columns = [*REQUIRED, "role", *conds]
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with open(p, "w", newline="", encoding="utf-8") as fh:
        if comment:
            for ln in str(comment).splitlines():
                fh.write(f"# {ln}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(columns)
        for d in dicts:
            cells = []
            for c in columns:
                v = d.get(c)
                if c == "role":
                    cells.append(v or DEFAULT_ROLE)
                elif v is None or v == "":
                    cells.append("")
                else:
                    cells.append(_fmt_cell(v))
            w.writerow(cells)
    return p
