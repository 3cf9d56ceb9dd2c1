"""Calibrated parameters written for the engine a user runs in production (``surrogate-cal export``).

`calibrated(run_dir)` reads what a calibration wrote (``summary.json`` of ``run``, else
``adaptive.json``, else ``multi_fidelity.json``: the solution, the config file and the preset);
`export(...)` writes the config with those values in one of three forms:

- ``yaml``: a config fragment (materials, interactions, contact model) to ``extends:`` from or to
  paste, in this package's conventions;
- ``liggghts``: the LIGGGHTS 3.8 lines that set the same materials and contact model (``fix
  property/global`` per atom type, ``pair_style gran ...``), as `experiments.engines.liggghts`
  writes them in its decks;
- ``edem-table``: a Markdown table of the values to type into EDEM's material and interaction
  dialogs, converted to EDEM's conventions.

Conventions that differ are converted and said (`Conversion`): EDEM's standard rolling friction
(type A, lever arm R_i: this package's default) and LIGGGHTS' ``cdt`` (lever arm R*, the relative
rotation) give the same torque between equal spheres when mu_cdt = 2 mu_A, and against a wall when
mu_cdt = mu_A (R* = R); this package's cohesion F = k A with A the exact lens circle (LIGGGHTS
``sjkr``: about pi R delta between equal spheres, 2 pi R delta against a wall) is written as is for
LIGGGHTS, and for EDEM's Linear Cohesion, whose area is inferred from EDEM's help as 2 pi R delta
for both (to be checked against its equations), with k / 2 for particle pairs. Where no equivalent exists (JKR in LIGGGHTS public, clumps in LIGGGHTS
public) a warning says so; the values are still listed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from core.errors import ConfigError

FORMATS = ("yaml", "liggghts", "edem-table")
SOURCES = ("summary.json", "adaptive.json", "multi_fidelity.json")


@dataclass
class Export:
    text: str
    warnings: list[str] = field(default_factory=list)


def calibrated(run_dir: str | Path) -> tuple[dict[str, float], str | None, str | None, str]:
    """(the calibrated parameters, the config file, the preset, the file they came from) of a
    calibration's output folder."""
    run_dir = Path(run_dir)
    for name in SOURCES:
        path = run_dir / name
        if not path.is_file():
            continue
        res = json.loads(path.read_text(encoding="utf-8"))
        prov = res.get("provenance") or {}
        params = res.get("parameters")
        if not params and "designs" in res:  # multi-fidelity: each design's optimum
            params = {}
            for name, d in res["designs"].items():
                for k, v in (d.get("multi_fidelity_optimum") or {}).items():
                    if k in params and abs(params[k] - v) > 1e-12 * max(1.0, abs(v)):
                        raise ConfigError(f"{path}: designs give {k} two values ({params[k]:.6g} and {v:.6g} in "
                                          f"{name}); fix: calibrate them jointly (surrogate-cal adaptive) or "
                                          "export one design's values by hand")
                    params[k] = v
        if not params:
            raise ConfigError(f"{path}: holds no calibrated parameters; fix: export the folder of a finished "
                              f"calibration (surrogate-cal run, adaptive or multi-fidelity)")
        return ({k: float(v) for k, v in params.items()}, res.get("config") or prov.get("config"),
                res.get("preset") or prov.get("preset"), str(path))
    if not run_dir.is_dir():
        raise ConfigError(f"export: {run_dir} is not a folder; allowed: the --out folder of surrogate-cal run, "
                          "adaptive or multi-fidelity")
    raise ConfigError(f"export: {run_dir} holds none of {', '.join(SOURCES)}; fix: give the --out folder of a "
                      "finished calibration (surrogate-cal run, adaptive or multi-fidelity)")


def resolved_common(config: str, preset: str | None, params: dict[str, float]):
    """The config's shared sections at ``preset`` with the calibrated ``params`` set (validated)."""
    from experiments.config import load_config, resolve

    raw = load_config(config)
    test = next(iter(raw.get("experiments") or {}), None)
    if test is None:
        raise ConfigError(f"{config}: no experiments section")
    from experiments import get_experiment

    return resolve(raw, test, preset, tuple(params.items()), get_experiment(test).Settings)


def _has_clumps(cfg) -> bool:
    from dem.build import template_from_spec

    return any(len(template_from_spec(n, spec).radii) > 1 for n, spec, _ in cfg.common.soil_mix())


def _is_wall_pair(cfg, spec) -> bool:
    soil = cfg.common.soil.material
    return (spec.materials[0] == soil) != (spec.materials[1] == soil)


def to_yaml(cfg, params, source) -> Export:
    import yaml

    c = cfg.common
    data = {
        "contact": c.contact.model_dump(),
        "materials": {n: m.model_dump() for n, m in c.materials.items()},
        "interactions": {n: {k: v for k, v in s.model_dump().items() if v is not None}
                         for n, s in c.interactions.items()},
    }
    head = (f"# calibrated by surrogate-cal ({source}); preset {cfg.preset}\n"
            f"# calibrated parameters: {', '.join(f'{k} = {v:.6g}' for k, v in params.items())}\n")
    return Export(head + yaml.safe_dump(data, sort_keys=False))


def _rolling_factor_for_cdt(cfg, spec) -> float:
    """mu_cdt / mu_A giving the same torque: 2 between equal spheres (R* = R / 2), 1 against a wall."""
    return 1.0 if _is_wall_pair(cfg, spec) else 2.0


def to_liggghts(cfg, params, source) -> Export:
    from experiments.engines.liggghts import atom_types, contact_lines

    c = cfg.common
    warnings = []
    types = atom_types(c)
    converted = c
    if c.contact.rolling == "type_a":
        warnings.append("contact.rolling type_a (EDEM's standard rolling friction) has no LIGGGHTS equivalent; written "
                        "as rolling_friction cdt with mu_r x 2 for particle pairs (the same torque between equal "
                        "spheres at rest on each other) and x 1 against walls. cdt acts on the relative rotation and "
                        "its lever arm is R*, so rolling of unequal or clumped particles differs: calibrate with "
                        "contact.rolling: cdt for an exact transfer")
        inter = {n: s.model_copy(update={"rolling_friction": s.rolling_friction * _rolling_factor_for_cdt(cfg, s)})
                 for n, s in c.interactions.items()}
        converted = c.model_copy(update={"interactions": inter,
                                         "contact": c.contact.model_copy(update={"rolling": "cdt"})})
    if c.contact.rolling == "type_c":
        warnings.append("contact.rolling type_c is written as rolling_friction epsd: the same spring-dashpot between "
                        "particles, but at a wall LIGGGHTS' epsd resists the particle's own rotation, where type C "
                        "resists its rotation relative to the wall: on walls that turn (a tilting plate, a rotating "
                        "drum) the two differ (docs/engines.md)")
    if any(s.surface_energy for s in c.interactions.values()):
        warnings.append("surface_energy (JKR) has no equivalent in public LIGGGHTS 3.8 (cohesion sjkr is linear): "
                        "the lines below leave it out")
    if _has_clumps(cfg):
        warnings.append("the soil's particles are clumps: public LIGGGHTS has no multisphere (the premium version "
                        "has); the contact lines hold, the particle templates must be made another way")
    contact, gstring = contact_lines(converted, types)
    lines = [f"# calibrated by surrogate-cal ({source}); preset {cfg.preset}",
             f"# atom types: {', '.join(f'{t} = {n}' for n, t in types.items())}",
             *contact,
             f"# walls: fix ... wall/gran {gstring} mesh n_meshes ... meshes ...",
             "# particle densities (particletemplate/sphere ... density constant): "
             + ", ".join(f"{n} {c.materials[n].density:g}" for n in types)]
    return Export("\n".join(lines) + "\n", warnings)


def to_edem_table(cfg, params, source) -> Export:
    c = cfg.common
    warnings = []
    rows = ["| material | density (kg/m3) | shear modulus (Pa) | Poisson's ratio |", "|---|---|---|---|"]
    rows += [f"| {n} | {m.density:g} | {m.shear_modulus:.4g} | {m.poisson_ratio:g} |" for n, m in c.materials.items()]
    rolling = c.contact.rolling
    model = {"type_a": "Standard Rolling Friction", "cdt": "Standard Rolling Friction (converted from cdt)",
             "type_c": "Type C Rolling Friction", "none": "no rolling friction"}[rolling]
    if rolling == "cdt":
        warnings.append("contact.rolling cdt (LIGGGHTS) is written as EDEM's Standard Rolling Friction with mu_r / 2 "
                        "for particle pairs and mu_r against walls (the same torque between equal spheres); the two "
                        "differ for unequal or clumped particles")
    coh = any(s.cohesion for s in c.interactions.values())
    if coh:
        warnings.append("cohesion: this package's F = k A uses the exact lens area (LIGGGHTS sjkr: about pi R delta "
                        "between equal spheres); EDEM's Linear Cohesion (v1) area is inferred as 2 pi R delta from "
                        "its help's ratios, so k is halved for particle pairs here (walls: unchanged). Check "
                        "against the EDEM help equations before relying on it")
    head = ("| interaction | coefficient of restitution | coefficient of static friction | "
            f"coefficient of rolling friction ({model}) | cohesion energy density (J/m3, Linear Cohesion v1) | "
            "surface energy (J/m2, JKR) |")
    rows += ["", head, "|---|---|---|---|---|---|"]
    for n, s in c.interactions.items():
        wall = _is_wall_pair(cfg, s)
        mu_r = s.rolling_friction / (1.0 if wall else 2.0) if rolling == "cdt" else s.rolling_friction
        k = s.cohesion if wall else s.cohesion * 0.5
        mu_text = "-" if rolling == "none" else f"{mu_r:.4g}"
        rows.append(f"| {n} ({s.materials[0]}-{s.materials[1]}) | {s.restitution:.4g} | {s.static_friction:.4g} | "
                    f"{mu_text} | {k:.4g} | {s.surface_energy:.4g} |")
    if rolling == "type_c":
        rows.append("")
        rows.append("Type C rolling damping ratio per interaction: "
                    + ", ".join(f"{n} {s.rolling_damping:g}" for n, s in c.interactions.items()))
    if any(s.surface_energy for s in c.interactions.values()):
        warnings.append("surface_energy: this package follows the force formula of EDEM's Hertz-Mindlin with JKR "
                        "(pull-off 3 pi gamma R*, not the help's quoted 3/2 pi gamma R*): enter gamma as is")
    text = (f"Calibrated by surrogate-cal ({source}); preset {cfg.preset}; Hertz-Mindlin (no slip).\n"
            f"Calibrated parameters: {', '.join(f'{k} = {v:.6g}' for k, v in params.items())}\n\n"
            + "\n".join(rows) + "\n")
    return Export(text, warnings)


def export(run_dir: str | Path, fmt: str, config: str | None = None) -> Export:
    """The calibration in ``run_dir`` in format ``fmt`` (module docstring); ``config`` overrides
    the config file the calibration names."""
    if fmt not in FORMATS:
        raise ConfigError(f"export --format: {fmt!r} is not known; allowed: {', '.join(FORMATS)}")
    params, cfg_file, preset, source = calibrated(run_dir)
    cfg_file = config or cfg_file
    if not cfg_file or not Path(cfg_file).is_file():
        raise ConfigError(f"export: the config file of {source} ({cfg_file!r}) is not found; fix: pass it with "
                          "--config FILE")
    cfg = resolved_common(cfg_file, preset, params)
    return {"yaml": to_yaml, "liggghts": to_liggghts, "edem-table": to_edem_table}[fmt](cfg, params, source)
