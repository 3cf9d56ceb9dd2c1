"""The entry points: `parse_scene` (a mapping) and `load_scene` (a YAML file)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from core.errors import ConfigError
from core.validation import convert_error, raise_problems, read_yaml, show
from .. import plausible as pl
from .checks import SceneView, cross_check
from .model import Scene


def parse_scene(
    data: Mapping[str, Any], base_dir: str | os.PathLike | None = None, *, _source: str = "scene"
) -> Scene:
    """Validate a scene mapping (as read from YAML).

    Parameters
    ----------
    data : mapping
        The scene; not modified.
    base_dir : path, optional
        Folder that relative file paths (STL meshes) are resolved against; the current working
        directory when None.

    Raises
    ------
    ConfigError
        Listing every problem found, one per line.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{_source}: the scene must be a mapping of keys to values (got {show(data)}); "
            "fix: start from scenes/demo_pile.yaml"
        )
    base = None if base_dir is None else str(Path(base_dir).expanduser().absolute())
    problems = cross_check(SceneView.from_raw(data))
    try:
        scene = Scene.model_validate(dict(data), context={"base_dir": base})
    except ValidationError as exc:
        converted = []
        for err in exc.errors(include_url=False):
            converted.extend(convert_error(err, Scene, "scene"))
        raise_problems(converted + problems, _source)
    if problems:  # cannot happen when the model validated, but never hand back an unchecked scene
        raise_problems(problems, _source)
    pl.check([(scene, "")], scene.allow_implausible, _source)
    return scene


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a YAML scene file.

    Relative file paths inside (STL meshes) are resolved against the scene file's folder and
    stored absolute.

    Raises
    ------
    ConfigError
        For a missing or unreadable file, a YAML syntax error (with file and line) or any invalid
        content (all problems listed).
    """
    data, p = read_yaml(path, "scene")
    return parse_scene(data, base_dir=p.parent, _source=f"scene file {p}")
