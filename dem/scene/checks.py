"""Cross-reference checks of a scene (materials, templates and pairs named exist; interactions complete;
insertions inside the domain). They run on the raw mapping too, so that they are reported together with
the per-field problems instead of only after those are fixed."""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional


from core.validation import did_you_mean, fmt_num, problem_line

from .common import BUILTIN_TEMPLATES
if TYPE_CHECKING:
    from .model import Scene


@dataclass
class SceneView:
    materials: Optional[list[str]]  # None: materials section unusable (reported elsewhere)
    templates: list[str]
    interactions: list[tuple[int, tuple[str, str]]]
    insertions: list[tuple[int, Optional[str], Optional[str], list[str]]]  # index, name, material, mixture
    walls: list[tuple[int, Optional[str], Optional[str]]]  # index, name, material

    @classmethod
    def from_scene(cls, s: Scene) -> SceneView:
        return cls(
            materials=list(s.materials),
            templates=list(s.templates),
            interactions=[(i, it.materials) for i, it in enumerate(s.interactions)],
            insertions=[(i, x.name, x.material, list(x.mixture)) for i, x in enumerate(s.insertions)],
            walls=[(i, w.name, w.material) for i, w in enumerate(s.walls)],
        )

    @classmethod
    def from_raw(cls, data: Mapping) -> SceneView:
        def seq(key):
            v = data.get(key)
            return list(enumerate(v)) if isinstance(v, list) else []

        def text(entry, key):
            v = entry.get(key) if isinstance(entry, Mapping) else None
            return v if isinstance(v, str) else None

        mats = data.get("materials")
        tmpl = data.get("templates")
        interactions = []
        for i, e in seq("interactions"):
            pair = e.get("materials") if isinstance(e, Mapping) else None
            if isinstance(pair, (list, tuple)) and len(pair) == 2 and all(isinstance(m, str) for m in pair):
                interactions.append((i, (pair[0], pair[1])))
        insertions = []
        for i, e in seq("insertions"):
            mix = e.get("mixture") if isinstance(e, Mapping) else None
            names = [k for k in mix if isinstance(k, str)] if isinstance(mix, Mapping) else []
            insertions.append((i, text(e, "name"), text(e, "material"), names))
        return cls(
            materials=[k for k in mats if isinstance(k, str)] if isinstance(mats, Mapping) else None,
            templates=[k for k in tmpl if isinstance(k, str)] if isinstance(tmpl, Mapping) else [],
            interactions=interactions,
            insertions=insertions,
            walls=[(i, text(e, "name"), text(e, "material")) for i, e in seq("walls")],
        )


def required_pairs(particle: tuple[str, ...], wall: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    pairs: dict[frozenset, tuple[str, str]] = {}
    p_sorted = sorted(set(particle))
    for a, b in itertools.combinations_with_replacement(p_sorted, 2):
        pairs.setdefault(frozenset((a, b)), (a, b))
    for a in p_sorted:
        for w in sorted(set(wall)):
            pairs.setdefault(frozenset((a, w)), tuple(sorted((a, w))))
    return tuple(pairs.values())


def cross_check(v: SceneView) -> list[str]:
    out: list[str] = []

    def unique(items, section):
        seen: dict[str, int] = {}
        for i, name in items:
            if name is None:
                continue
            if name in seen:
                out.append(
                    problem_line(
                        f"{section}[{i}].name",
                        f"duplicate name, already used by {section}[{seen[name]}]",
                        name,
                        f"a name not used by another entry of {section}",
                        "rename one of them",
                    )
                )
            else:
                seen[name] = i

    unique([(i, n) for i, n, _, _ in v.insertions], "insertions")
    unique([(i, n) for i, n, _ in v.walls], "walls")

    for name in v.templates:
        if name in BUILTIN_TEMPLATES:
            out.append(
                problem_line(
                    f"templates.{name}",
                    "this name is a builtin template",
                    name,
                    f"any name except {', '.join(BUILTIN_TEMPLATES)}",
                    "rename the template (a builtin can be used without listing it)",
                )
            )

    known_templates = list(BUILTIN_TEMPLATES) + [t for t in v.templates if t not in BUILTIN_TEMPLATES]
    for i, _, _, mixture in v.insertions:
        for t in mixture:
            if t not in known_templates:
                out.append(
                    problem_line(
                        f"insertions[{i}].mixture.{t}",
                        "unknown template",
                        t,
                        ", ".join(known_templates),
                        did_you_mean(t, known_templates) + "define it under templates or use a builtin",
                    )
                )

    if not v.materials:  # missing, malformed or empty: reported by the field checks
        return out
    mats = v.materials
    allowed_mats = ", ".join(mats)

    def known(name, path):
        if name is None:
            return False
        if name in mats:
            return True
        out.append(
            problem_line(
                path,
                f"unknown material {name!r}",
                name,
                f"a material defined under materials: {allowed_mats}",
                did_you_mean(name, mats) + "define it under materials or correct the name",
            )
        )
        return False

    particle = tuple(m for i, _, m, _ in v.insertions if known(m, f"insertions[{i}].material"))
    wall = tuple(m for i, _, m in v.walls if known(m, f"walls[{i}].material"))

    given: dict[frozenset, int] = {}
    for i, pair in v.interactions:
        ok = [known(m, f"interactions[{i}].materials") for m in dict.fromkeys(pair)]
        if not all(ok):
            continue
        key = frozenset(pair)
        if key in given:
            out.append(
                problem_line(
                    f"interactions[{i}].materials",
                    f"duplicate pair ({pair[0]}, {pair[1]}), already given by interactions[{given[key]}] "
                    "(pairs are unordered)",
                    list(pair),
                    "one entry per unordered material pair",
                    "delete one of the two entries",
                )
            )
        else:
            given[key] = i

    for a, b in required_pairs(particle, wall):
        if frozenset((a, b)) not in given:
            out.append(
                problem_line(
                    "interactions",
                    f"missing interaction for the material pair ({a}, {b}), which can touch",
                    [sorted(k) if len(k) == 2 else sorted(k) * 2 for k in given],
                    "one entry for every particle-particle and particle-wall material pair",
                    f"add - {{materials: [{a}, {b}], restitution: ..., static_friction: ..., "
                    "rolling_friction: ...}",
                )
            )
    return out


def placement_check(s: Scene) -> list[str]:
    out = []
    for i, ins in enumerate(s.insertions):
        lo, hi = ins.region.bounds()
        if not s.domain.contains_box(lo, hi):
            out.append(
                problem_line(
                    f"insertions[{i}].region",
                    "reaches outside the domain, so particles placed there would be removed at once",
                    {"lower": list(lo), "upper": list(hi)},
                    f"a region inside domain lower {list(s.domain.lower)}, upper {list(s.domain.upper)}",
                    "move or shrink the region, or enlarge the domain",
                )
            )
        if ins.start >= s.duration:
            out.append(
                problem_line(
                    f"insertions[{i}].start",
                    f"is not before the end of the run (duration = {fmt_num(s.duration)} s)",
                    ins.start,
                    f"0 <= start < {fmt_num(s.duration)} s",
                    "start earlier or raise duration",
                )
            )
    return out
