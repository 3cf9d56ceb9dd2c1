"""What every command shares: progress bars, the sweep progress callback, the study of a command."""

from __future__ import annotations

import sys


LOG_EVERY_S = 30.0  # progress lines off a terminal: at most one per task this often (and at its end)


def progress_bars(stream=None):
    """Progress of a long command on stderr: rich bars on a terminal; elsewhere (a log file, a
    pipe, a batch job) `ProgressLines`, so a long ``diagnose`` still says how far it is."""
    stream = sys.stderr if stream is None else stream
    if not stream.isatty():
        return ProgressLines(stream)
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
        TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(), transient=False, console=None,
    )


class ProgressLines:
    """The part of rich's ``Progress`` the commands use (``add_task``, ``update``, a context), written
    as plain timestamped lines: a task's first update, then at most one line every ``every_s``
    seconds, and its last (complete) state."""

    def __init__(self, stream, every_s: float = LOG_EVERY_S, clock=None):
        import time

        self.stream, self.every_s, self.clock = stream, every_s, clock or time.monotonic
        self.tasks: list[dict] = []

    def __enter__(self) -> "ProgressLines":
        return self

    def __exit__(self, *exc) -> None:
        for t in self.tasks:  # the last state of a task that changed since its last line
            if t["pending"]:
                self._line(t)

    def add_task(self, description: str, total: float | None = 1.0, **_) -> int:
        self.tasks.append({"description": description, "total": total, "completed": 0.0, "last": None,
                           "pending": False, "done": False})
        return len(self.tasks) - 1

    def update(self, task_id: int, completed: float | None = None, description: str | None = None, **_) -> None:
        t = self.tasks[task_id]
        if completed is not None:
            t["completed"] = float(completed)
        if description is not None:
            t["description"] = description
        finished = bool(t["total"]) and t["completed"] >= t["total"]
        now = self.clock()
        if t["done"]:
            return
        if t["last"] is None or finished or now - t["last"] >= self.every_s:
            self._line(t, now)
            t["done"] = finished
        else:
            t["pending"] = True

    def _line(self, t: dict, now: float | None = None) -> None:
        import datetime

        pct = f" ({100.0 * t['completed'] / t['total']:.0f} %)" if t["total"] else ""
        stamp = datetime.datetime.now().strftime("%H:%M:%S")
        print(f"[{stamp}] {t['description']}{pct}", file=self.stream, flush=True)
        t["last"], t["pending"] = (self.clock() if now is None else now), False


def sweep_bars(prog, prefix: str = ""):
    """A sweep progress callback ``(name, summary, remaining, eta)``: one bar per design or stage
    showing done (cached), failed, to go and the time left."""
    tasks: dict[str, int] = {}

    def progress(name: str, summary, remaining: int, eta) -> None:
        if name not in tasks:
            tasks[name] = prog.add_task(f"{prefix}{name}", total=summary.total)
        eta_text = "" if eta is None else f", about {eta:.0f} s left"
        prog.update(tasks[name], completed=summary.done + summary.failed,
                    description=f"{prefix}{name}: {summary.done} done ({summary.cached} cached), "
                                f"{summary.failed} failed, {remaining} to go{eta_text}")

    return progress


def study_of(args):
    """The study of a command: its config (validated once, as each stage first needs a section),
    preset, output folder and results store (``--store``, else the output folder's); ``--engine``
    sets the config's ``engine.kind``."""
    from surrogate_cal.study import Study

    study = Study.load(args.config, getattr(args, "preset", None), args.out, getattr(args, "store", None))
    return with_engine(study, getattr(args, "engine", None))


def with_engine(study, kind: str | None):
    """``study`` with its config's ``engine.kind`` set to ``kind`` (None: as it is)."""
    from dataclasses import replace

    if kind is None:
        return study
    raw = dict(study.raw)
    raw["engine"] = {**(raw.get("engine") or {}), "kind": kind}
    return replace(study, raw=raw)
