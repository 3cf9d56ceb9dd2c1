"""Which simulator runs a lab test: this package's DEM engine, LIGGGHTS, or any command.

A lab test's definition (materials, interactions, particle templates, walls, insertion, procedure,
read-out) is the config; the ``engine`` section says what integrates it::

    engine: {kind: dem}                                  # default: dem/ (every test, every feature)
    engine: {kind: liggghts, ranks: 2}                   # LIGGGHTS 3.8 (experiments.engines.liggghts)
    engine: {kind: command, command: [python, my_yade_test.py], version: "yade 2023.02, script v3"}

`run_on_engine` is what `experiments.run.run_experiment` calls; the sweeps, the store, the
surrogates, the search, the loop and the reports sit above it and do not know which engine ran.
The section is part of the shared config, so it is part of every run's config hash: a run made by
another engine (or another command, or another version string of it) is another run in the store.

- ``dem``: the test's own ``run`` on the numba engine.
- ``liggghts`` (`experiments.engines.liggghts`): the test's apparatus, built as for the DEM engine,
  written as a LIGGGHTS input deck (walls as STL meshes, insertion, contact model strings), run
  serial or with ``mpirun -np ranks``, the final dump read back and measured by the same procedure
  (`experiments.measure`). What LIGGGHTS cannot express is refused by name.
- ``command`` (`experiments.engines.command`): any program that reads the run's parameters as JSON
  (on standard input, and in the file ``input.json`` whose path is ``$SURROGATE_CAL_INPUT`` and
  replaces ``{input}`` in the command) and prints the test's value as JSON.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional, Union

from pydantic import Field, model_validator

from core.validation import Bool, Int, Model, Real, fail

KINDS = ("dem", "liggghts", "command")
# how a run is started, not what it computes: left out of the config hash (a store key), so turning
# keep_files on to debug, or a longer timeout, does not re-key the stored runs
RUN_ONLY = ("timeout_s", "keep_files", "executable", "mpirun", "mpirun_args")


class EngineSpec(Model):
    """``engine``: the simulator behind the lab tests (module docstring)."""

    kind: Literal["dem", "liggghts", "command"] = Field(
        "dem", description="dem (this package's engine), liggghts (LIGGGHTS 3.8 input decks) or command "
                           "(any program: parameters as JSON in, the test's value as JSON out)")
    command: Optional[Union[str, list[str]]] = Field(
        None, description="kind command: the program and its arguments (a list, or one string split like a "
                          "shell would); {input} is replaced by the input file's path, {out} by the run's folder")
    version: Optional[str] = Field(
        None, description="kind command: the program's version string (part of every stored run's key: change it "
                          "when the program's results change)")
    timeout_s: Optional[Real] = Field(
        None, gt=0, description="kind command or liggghts: wall-time limit of one run (s); null = none (the "
                                "calibration's max_run_seconds still applies)")
    executable: str = Field("liggghts", description="kind liggghts: the LIGGGHTS executable")
    ranks: Int = Field(1, ge=1, description="kind liggghts: MPI ranks (1 = serial, no mpirun)")
    mpirun: str = Field("mpirun", description="kind liggghts: the MPI launcher used when ranks > 1")
    mpirun_args: list[str] = Field(
        default_factory=lambda: ["--allow-run-as-root", "--oversubscribe"],
        description="kind liggghts: extra launcher arguments before -np")
    keep_files: Bool = Field(
        False, description="kind liggghts or command: keep the work folder (deck, meshes, dumps, logs) of runs "
                           "that write no output folder (sweeps); runs with an output folder always keep it")

    @model_validator(mode="after")
    def _command_needs_its_program(self) -> "EngineSpec":
        if self.kind == "command":
            if not self.command:
                fail("engine kind command needs the program to run", got=self.command,
                     allowed="a list such as [python, my_test.py] or one string",
                     fix="set engine.command", sub="command")
            if not self.version:
                fail("engine kind command needs the program's version string (it keys the stored runs)",
                     got=self.version, allowed="any text, e.g. 'yade 2023.02, my script v3'",
                     fix="set engine.version; change it whenever the program's results change", sub="version")
        elif self.command is not None or self.version is not None:
            fail(f"engine.command and engine.version belong to kind command, not {self.kind}",
                 got={"command": self.command, "version": self.version}, allowed="kind: command with them",
                 fix="set engine.kind: command, or drop command and version", sub="command")
        return self


def run_on_engine(exp, cfg, seed: int, out: Path | None, progress=None, threads: int | None = None):
    """Run experiment ``exp`` (a registered test) on the engine of ``cfg.common.engine``; returns
    its `ExperimentResult`."""
    spec: EngineSpec = cfg.common.engine
    if spec.kind == "dem":
        return exp.run(cfg, seed, out, progress, threads)
    if spec.kind == "command":
        from experiments.engines.command import run_command

        return run_command(exp, cfg, seed, out, progress)
    from experiments.engines.liggghts import run_liggghts

    return run_liggghts(exp, cfg, seed, out, progress)
