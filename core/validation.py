"""The validation kit every layer shares: field types, error conversion, strict YAML reading.

Schemas (the scene in `dem.scene`, the configs of `experiments` and `surrogate_cal`) are pydantic
models built from the types here (`Model`, `Real`, `Int`, `Bool`, `Vec3`, ...); `validate_model`
turns every problem pydantic finds into one line of a single `core.errors.ConfigError` in the form
``dotted.key.path: problem (got VALUE); allowed: ...; fix: ...``. A validator reports a problem of
its own with `fail` (the message's parts; ``sub`` extends the key path). `read_yaml` reads a YAML
file strictly (a key given twice is an error).

Nothing here imports the engine or numba.
"""

from __future__ import annotations

import difflib
import math
import os
import types
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import annotated_types as at
import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Strict, ValidationError
from pydantic_core import PydanticCustomError

from .errors import ConfigError

_FRACTION_SUM_TOL = 1e-6
# the error type of a model validator that reports finished problem lines (ctx["problems"])
CONSISTENCY = "scene_consistency"
# the word for each discriminated union of models, by its tags in order ("unknown wall kind")
UNION_WORDS: dict[tuple[str, ...], str] = {}


def register_union_word(union: Any, word: str) -> None:
    """Name the variants of a discriminated union of models (with a Literal ``kind``) in messages."""
    UNION_WORDS[tuple(_variants(_strip(union)))] = word


# --------------------------------------------------------------------------------------------------
# Error helpers
# --------------------------------------------------------------------------------------------------


def fail(problem: str, *, got: Any = "", allowed: str = "", fix: str = "", sub: str = "") -> None:
    """Raise the one custom pydantic error type this module uses; `sub` extends the key path."""
    raise PydanticCustomError(
        "scene_value",
        "{problem}",
        {"problem": problem, "got": got, "allowed": allowed, "fix": fix, "sub": sub},
    )


def show(value: Any, limit: int = 80) -> str:
    if isinstance(value, tuple):
        value = list(value)
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def fmt_num(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


# --------------------------------------------------------------------------------------------------
# Numbers and vectors
# --------------------------------------------------------------------------------------------------


def _to_float(value: Any, *, allow_inf: bool = False) -> float:
    """Coerce a YAML scalar to float. PyYAML reads ``1e8`` (no dot) as a string, so numeric strings
    are accepted; booleans and other strings are not."""
    if isinstance(value, bool):
        fail("expected a number, not a boolean", got=value, allowed="a number", fix="write a number")
    if isinstance(value, (int, float)):
        x = float(value)
    elif isinstance(value, str):
        try:
            x = float(value.strip())
        except ValueError:
            fail(
                "expected a number, got text",
                got=value,
                allowed="a number such as 0.25, 1.0e8 or 1e8",
                fix="write a plain number (no units or words)",
            )
    else:
        fail("expected a number", got=value, allowed="a number", fix="write a single number")
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        fail(
            "must be a finite number",
            got=value,
            allowed="a finite number" + (" or .inf" if allow_inf else ""),
            fix="write a finite number",
        )
    return x


def _real(value: Any) -> Any:
    return _to_float(value)


def _real_or_inf(value: Any) -> Any:
    return _to_float(value, allow_inf=True)


def _integer(value: Any) -> Any:
    x = _to_float(value)
    if x != int(x):
        fail("must be a whole number", got=value, allowed="an integer", fix="drop the fractional part")
    return int(x)


def _fixed_numbers(n: int, what: str):
    def check(value: Any) -> tuple[float, ...]:
        if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__") or len(value) != n:
            fail(
                f"must be a list of exactly {n} finite numbers {what}",
                got=value,
                allowed=f"{what}, e.g. [{', '.join(['0'] * n)}]",
                fix=f"give {n} numbers in square brackets",
            )
        out = []
        for i, item in enumerate(value):
            try:
                out.append(_to_float(item))
            except PydanticCustomError as err:
                fail(
                    f"must be a list of exactly {n} finite numbers {what}; item {i}: {err.message()}",
                    got=value,
                    allowed=what,
                    fix=f"give {n} numbers in square brackets",
                )
        return tuple(out)

    return check


def _name_pair(value: Any) -> tuple[str, str]:
    if (
        isinstance(value, (str, bytes, Mapping))
        or not hasattr(value, "__len__")
        or len(value) != 2
        or not all(isinstance(v, str) for v in value)
    ):
        fail(
            "must be a list of exactly 2 material names",
            got=value,
            allowed="[name_a, name_b] (the same name twice for a material with itself)",
            fix="write e.g. [soil, steel]",
        )
    return (value[0], value[1])


Real = Annotated[float, BeforeValidator(_real)]
RealOrInf = Annotated[float, BeforeValidator(_real_or_inf)]
Int = Annotated[int, BeforeValidator(_integer)]
Bool = Annotated[bool, Strict()]
Vec3 = Annotated[tuple[float, float, float], BeforeValidator(_fixed_numbers(3, "[x, y, z]"))]
Vec2 = Annotated[tuple[float, float], BeforeValidator(_fixed_numbers(2, "[a, b]"))]
Sphere4 = Annotated[tuple[float, float, float, float], BeforeValidator(_fixed_numbers(4, "[x, y, z, radius]"))]
NamePair = Annotated[tuple[str, str], BeforeValidator(_name_pair)]
Fraction = Annotated[Real, at.Ge(0)]



def check_fractions(mixture: dict) -> dict:
    """A mixture's mass fractions must sum to 1 (validator shared by every schema with a mixture)."""
    total = sum(mixture.values())
    if abs(total - 1.0) > _FRACTION_SUM_TOL:
        fail(
            f"mass fractions must sum to 1 (they sum to {total:.9g})",
            got=mixture,
            allowed=f"fractions >= 0 with sum 1 (within {_FRACTION_SUM_TOL:g})",
            fix="rescale the fractions so that they add up to 1",
        )
    return mixture


class Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

def problem_line(path: str, problem: str, got: Any, allowed: str, fix: str) -> str:
    got_text = "nothing" if got is MISSING else show(got)
    return f"{path}: {problem} (got {got_text}); allowed: {allowed}; fix: {fix}"


MISSING = object()


def did_you_mean(name: str, options) -> str:
    close = difflib.get_close_matches(name, list(options), n=1, cutoff=0.6)
    return f"did you mean {close[0]!r}? " if close else ""


# --------------------------------------------------------------------------------------------------
# Converting pydantic errors
# --------------------------------------------------------------------------------------------------


def _strip(ann: Any) -> Any:
    """Remove Annotated and Optional wrappers."""
    while True:
        origin = get_origin(ann)
        if origin is Annotated:
            ann = get_args(ann)[0]
            continue
        if origin in (Union, types.UnionType):
            args = [a for a in get_args(ann) if a is not type(None)]
            if len(args) == 1:
                ann = args[0]
                continue
        return ann


def _is_model(ann: Any) -> bool:
    return isinstance(ann, type) and issubclass(ann, BaseModel)


def _variants(ann: Any) -> dict[str, type]:
    """Tag -> model for a discriminated union of models with a Literal `kind`."""
    if get_origin(ann) not in (Union, types.UnionType):
        return {}
    out = {}
    for m in get_args(ann):
        if _is_model(m) and "kind" in m.model_fields:
            for tag in get_args(_strip(m.model_fields["kind"].annotation)):
                out[tag] = m
    return out


@dataclass
class _Where:
    path: str
    node: Any  # the annotation at the end of loc (None if unknown)
    parent: Any  # the annotation one step above
    field: Any  # FieldInfo when loc ends at a model field


def _walk(loc: tuple, root: Any, top: str) -> _Where:
    path = ""
    node: Any = root
    parent: Any = None
    field = None
    for part in loc:
        parent, field = node, None
        if _is_model(node) and isinstance(part, str):
            path += f".{part}" if path else part
            if part in node.model_fields:
                field = node.model_fields[part]
                node = _strip(field.annotation)
            else:
                node = None
            continue
        variants = _variants(node)
        if variants and isinstance(part, str) and part in variants:
            node = variants[part]  # the tag pydantic puts in loc is not a key of the file
            continue
        origin = get_origin(node)
        if isinstance(part, int):
            path += f"[{part}]"
            args = get_args(node)
            if origin is list and args:
                node = _strip(args[0])
            elif origin is tuple and args:
                node = _strip(args[min(part, len(args) - 1)])
            else:
                node = None
        else:
            part = str(part)
            path += (f".{part}" if path else part) if part.isidentifier() else f"[{part!r}]"
            node = _strip(get_args(node)[1]) if origin is dict else None
    return _Where(path or top, node, parent, field)


def _bounds_text(field, name: str) -> str:
    """'0 < restitution <= 1' from a field's Gt/Ge/Lt/Le metadata, or ''."""
    lo = hi = ""
    for m in getattr(field, "metadata", ()):
        if isinstance(m, at.Gt):
            lo = f"{fmt_num(m.gt)} < "
        elif isinstance(m, at.Ge):
            lo = f"{fmt_num(m.ge)} <= "
        elif isinstance(m, at.Lt):
            hi = f" < {fmt_num(m.lt)}"
        elif isinstance(m, at.Le):
            hi = f" <= {fmt_num(m.le)}"
    return f"{lo}{name}{hi}" if (lo or hi) else ""


def _describe(field, name: str) -> str:
    if field is None:
        return ""
    parts = [p for p in (_bounds_text(field, name), field.description or "") if p]
    return ", ".join(parts)


_BOUND_WORDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}


def convert_error(err: dict, root: Any, top: str = "config") -> list[str]:
    """The lines of problems of one pydantic error of a model ``root`` (``top`` names the document
    when the key path is empty)."""
    etype = err["type"]
    ctx = err.get("ctx") or {}
    if etype == CONSISTENCY:
        return list(ctx["problems"])
    loc = tuple(err["loc"])
    where = _walk(loc, root, top)
    path = where.path
    leaf = path.rsplit(".", 1)[-1]
    value = err.get("input", MISSING)
    # where the user can read the allowed keys: the schema's class and file
    schema_hint = ("see the scene schema in dem/scene/ (a module per section)" if top == "scene" else
                   f"see the schema {getattr(root, '__name__', 'of this section')} in "
                   f"{str(getattr(root, '__module__', '')).replace('.', '/')}.py")
    field_text = _describe(where.field, leaf)

    if etype == "scene_value":
        if ctx.get("sub"):
            sub = ctx["sub"]
            path = f"{path}{sub}" if sub.startswith("[") else f"{path}.{sub}"
        return [problem_line(path, ctx["problem"], ctx.get("got", value), ctx["allowed"], ctx["fix"])]

    if etype == "extra_forbidden":
        name = str(loc[-1])
        fields = list(where.parent.model_fields) if _is_model(where.parent) else []
        hint = did_you_mean(name, fields)
        return [
            problem_line(
                path,
                "unknown key",
                value,
                "keys " + ", ".join(fields),
                (hint + "correct the spelling") if hint else "remove it or correct the spelling",
            )
        ]

    if etype == "missing":
        return [
            problem_line(
                path,
                "required key is missing",
                MISSING,
                field_text or schema_hint,
                f"add {leaf}: <value>",
            )
        ]

    if etype in ("union_tag_invalid", "union_tag_not_found"):
        tags = list(_variants(where.node))
        disc = ctx.get("discriminator", "'kind'").strip("'")
        section = UNION_WORDS.get(tuple(tags), "variant")
        if etype == "union_tag_not_found":
            return [
                problem_line(
                    f"{path}.{disc}",
                    f"missing {section} kind",
                    MISSING,
                    ", ".join(tags),
                    f"add {disc}: <one of {', '.join(tags)}>",
                )
            ]
        tag = ctx.get("tag", value)
        return [
            problem_line(
                f"{path}.{disc}",
                f"unknown {section} kind",
                tag,
                ", ".join(tags),
                did_you_mean(str(tag), tags) + "use one of the allowed kinds",
            )
        ]

    if etype == "literal_error":
        options = [str(o) for o in get_args(where.node)] if get_origin(where.node) is Literal else []
        allowed = ", ".join(options) if options else str(ctx.get("expected", ""))
        return [
            problem_line(
                path,
                "not an allowed name",
                value,
                allowed,
                (did_you_mean(str(value), options) if options else "") + "use one of the allowed names",
            )
        ]

    if etype in _BOUND_WORDS:
        bound = next(iter(ctx.values()))
        return [
            problem_line(
                path,
                f"must be {_BOUND_WORDS[etype]} {fmt_num(bound)}",
                value,
                field_text or f"{leaf} {_BOUND_WORDS[etype]} {fmt_num(bound)}",
                f"set {leaf} to a value in that range",
            )
        ]

    if etype in ("model_type", "model_attributes_type", "dict_type") and _is_model(where.node):
        return [
            problem_line(
                path,
                "must be a mapping",
                value,
                "a mapping with keys " + ", ".join(where.node.model_fields),
                "write it as key: value lines (or {key: value, ...})",
            )
        ]

    if (loc and loc[-1] == "[key]") or etype == "invalid_key":
        key_path = _walk(loc[:-1], root, top).path
        return [
            problem_line(
                key_path,
                "every key must be text",
                value,
                "names and keys written as text",
                "quote the key (YAML reads yes/no/on/off/true/false as booleans and 1 as a number)",
            )
        ]

    simple = {
        "list_type": ("must be a list", "write it as '- item' lines or [a, b, ...]"),
        "string_type": ("must be text (a name)", "write a name"),
        "dict_type": ("must be a mapping", "write it as name: value lines (or {name: value, ...})"),
    }
    if etype in simple:
        problem, fix = simple[etype]
        return [problem_line(path, problem, value, field_text or schema_hint, fix)]

    if etype == "too_short":
        n = ctx.get("min_length", 1)
        return [
            problem_line(
                path,
                f"must have at least {n} entr{'y' if n == 1 else 'ies'}",
                value,
                field_text or schema_hint,
                "add the missing entries",
            )
        ]

    if etype in ("bool_type", "bool_parsing"):
        return [
            problem_line(path, "must be true or false", value, field_text or "true or false", "write true or false")
        ]

    return [
        problem_line(
            path,
            err["msg"],
            value,
            field_text or schema_hint,
            "correct the value",
        )
    ]


def raise_problems(problems: list[str], source: str) -> None:
    unique = list(dict.fromkeys(problems))
    n = len(unique)
    lines = "\n".join(f"  - {p}" for p in unique)
    raise ConfigError(f"{source}: {n} problem{'s' if n != 1 else ''}:\n{lines}")



class _UniqueKeyLoader(yaml.SafeLoader):
    """safe_load, except that a key given twice in one mapping is an error, not silently dropped."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    dup = key in seen
                except TypeError:
                    continue
                if dup:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"key {key!r} is given twice",
                        key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


class Replace(dict):
    """A mapping tagged ``!replace`` in a YAML file: where a config ``extends:`` another, it takes the
    inherited mapping's place instead of being merged into it (`experiments.config.load_config`)."""


def _construct_replace(loader: _UniqueKeyLoader, node: yaml.Node) -> Any:
    if isinstance(node, yaml.MappingNode):
        return Replace(loader.construct_mapping(node, deep=True))
    if isinstance(node, yaml.SequenceNode):  # a list replaces the inherited one anyway
        return loader.construct_sequence(node, deep=True)
    raise yaml.constructor.ConstructorError(
        None, None, "!replace applies to a mapping (or a list); a single value replaces the inherited one "
                    "without it", node.start_mark)


_UniqueKeyLoader.add_constructor("!replace", _construct_replace)


def plain(data: Any) -> Any:
    """``data`` with every `Replace` turned back into a plain dict (after the merge that reads them)."""
    if isinstance(data, dict):
        return {k: plain(v) for k, v in data.items()}
    if isinstance(data, list):
        return [plain(v) for v in data]
    return data


def read_text(path: Path, what: str, encoding: str = "utf-8", fix: str = "") -> str:
    """A text file's contents; ConfigError naming the file (``what`` it is) when it is missing or
    unreadable (``fix``: the advice for an unreadable one, after "; fix: ")."""
    try:
        return path.read_text(encoding=encoding)
    except FileNotFoundError:
        raise ConfigError(f"{what} file not found: {path}; fix: check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what} file {path} cannot be read: {exc}" + (f"; fix: {fix}" if fix else "")) from None


def read_yaml(path: str | os.PathLike, what: str = "scene") -> tuple[Any, Path]:
    """Read a YAML file strictly (a key given twice is an error); returns (data, absolute path).

    Raises ConfigError for a missing or unreadable file, a syntax error (with file and line) or
    an empty file.
    """
    p = Path(path).expanduser().absolute()
    text = read_text(p, what)
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{p}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(p)
        problem = ": ".join(s for s in (exc.context, exc.problem) if s)
        if "given twice" in (exc.problem or ""):
            raise ConfigError(f"{where}: {exc.problem}; fix: keep only one of the two entries") from None
        raise ConfigError(
            f"{where}: YAML syntax error: {problem}; fix: correct the YAML at that line "
            "(indentation, a missing ':' or an unclosed bracket are the usual causes)"
        ) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: YAML error: {exc}") from None
    if data is None:
        raise ConfigError(f"{p}: the {what} file is empty; fix: start from an example in scenes/ or configs/")
    return data, p


def validate_model(model: type, data: Mapping[str, Any], source: str, context: dict | None = None):
    """Validate ``data`` against the pydantic ``model`` (built from this module's field types);
    every problem becomes one line of a single ConfigError naming the key path, the value, what
    is allowed and the fix, as for scenes."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected a mapping of keys to values, got {show(data)}")
    try:
        return model.model_validate(dict(data), context=context or {})
    except ValidationError as exc:
        converted = []
        for err in exc.errors(include_url=False):
            converted.extend(convert_error(err, model))
        raise_problems(converted, source)
