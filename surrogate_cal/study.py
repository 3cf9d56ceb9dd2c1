"""A study: one config, read and validated once, with its preset, output folder and results store.

Every stage and command takes a `Study` instead of the raw config dict, so a section is checked
once (on first use: a command that needs no ``calibration`` section never validates one) and every
stage reads the same validated object::

    from surrogate_cal.study import Study
    from surrogate_cal.chain.pipeline import run_pipeline

    study = Study.load("configs/paper.yaml", preset="fast", out="out/paper")
    summary = run_pipeline(study, workers=2)

``raw`` stays the config as loaded (``extends:`` merged, ``_source`` set): runs are planned from it
(and from the per-version copies the model loop makes of it), and its hash is part of every store key.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

if TYPE_CHECKING:  # the sections' schemas live with the stages that own them
    from surrogate_cal.chain.calibration import CalibrationConfig
    from surrogate_cal.loop.model_fit import ModelSection
    from surrogate_cal.runs.store import ResultsStore

DEFAULT_STORE = "results.sqlite"


@dataclass(frozen=True, eq=False)
class Study:
    """The config ``raw`` run at ``preset`` (None: the config's ``default_preset``) into ``out``.

    Sections are validated on first access and kept (`calibration`, `model`); `store` is the one
    results store of the output folder (``calibration.store``, default results.sqlite), or the
    one at ``store_at``."""

    raw: Mapping[str, Any]
    preset: str | None = None
    out: Path = field(default=Path("out"))
    store_at: Path | None = None  # a results store elsewhere than the output folder's

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))
        if self.store_at is not None:
            object.__setattr__(self, "store_at", Path(self.store_at))

    @classmethod
    def load(cls, config: str | os.PathLike, preset: str | None = None, out: str | os.PathLike = "out",
             store_at: str | os.PathLike | None = None) -> "Study":
        """Read ``config`` (YAML, with its ``extends:`` chain) and make a study of it."""
        from experiments.config import load_config

        return cls(load_config(config), preset, Path(out), store_at)

    @property
    def source(self) -> str:
        """Where the config came from (its file), for messages and provenance."""
        return str(self.raw.get("_source", "config"))

    @property
    def chosen_preset(self) -> str | None:
        """The preset the runs use: the one asked for, else the config's ``default_preset``."""
        return self.preset if self.preset is not None else self.raw.get("default_preset")

    @property
    def has_calibration(self) -> bool:
        return self.raw.get("calibration") is not None

    @cached_property
    def calibration(self) -> "CalibrationConfig":
        """The validated ``calibration`` section (ConfigError naming the key when it is missing or bad)."""
        from surrogate_cal.chain.calibration import calibration_config

        return calibration_config(self.raw)

    @cached_property
    def model(self) -> "ModelSection":
        """The validated ``model`` section of the model-vs-measurement loop."""
        from surrogate_cal.loop.model_fit import model_section

        return model_section(self.raw)

    @property
    def designs(self) -> dict:
        """The calibration designs (name -> DesignSpec), for the commands of the calibration chain;
        ConfigError when the config has none (the model loop needs none)."""
        from core.errors import ConfigError

        designs = self.calibration.designs
        if not designs:
            raise ConfigError(
                f"{self.source}: calibration.designs: none given; the calibration chain (sweep, run, fit, search, "
                "verify, compare, adaptive) needs at least one; fix: add one (see configs/paper.yaml), or use a "
                "command of the model section (diagnose, run --measurements, validate)")
        return designs

    @property
    def store_path(self) -> Path:
        if self.store_at is not None:
            return self.store_at
        return self.out / (self.calibration.store if self.has_calibration else DEFAULT_STORE)

    @cached_property
    def store(self) -> "ResultsStore":
        """The results store of the output folder (created on first use)."""
        from surrogate_cal.runs.store import ResultsStore

        return ResultsStore(self.store_path)

    def measurements(self, path: str | os.PathLike) -> list:
        """A measurements table read for this study: checked against its config and preset, with the
        model section's uncertainty floors (``model.std_floor``, ``rel_std_floor``) when it has one."""
        from surrogate_cal.loop.measurements import load_measurements

        floors = {"std_floor": self.model.std_floor, "rel_std_floor": self.model.rel_std_floor} \
            if self.raw.get("model") is not None else {}
        return load_measurements(path, self.raw, preset=self.preset, **floors)

    @property
    def workers(self) -> int | None:
        """Worker processes of the config (``calibration.workers``; None: the CPU count)."""
        return self.calibration.workers if self.has_calibration else None

    @property
    def scheduler(self) -> str | None:
        return self.calibration.scheduler if self.has_calibration else None

    @property
    def max_run_seconds(self) -> float | None:
        return self.calibration.max_run_seconds if self.has_calibration else None
