"""What every command shares: progress bars, the sweep progress callback, the study of a command."""

from __future__ import annotations

import sys


def progress_bars():
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
        TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(), transient=False,
        disable=not sys.stderr.isatty(), console=None,
    )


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
    preset and output folder."""
    from surrogate_cal.study import Study

    return Study.load(args.config, args.preset, args.out)
