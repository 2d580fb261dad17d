"""Progress bars (rich) that degrade to nothing when disabled or not on a terminal."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


class _Bar:
    def __init__(self, progress, task):
        self._p, self._task = progress, task

    def advance(self, label: str = "", **fields: object) -> None:
        if self._p is not None:
            self._p.update(self._task, advance=1, status=label, **fields)

    def update(self, **fields: object) -> None:
        if self._p is not None:
            self._p.update(self._task, **fields)


@contextlib.contextmanager
def progress_bar(total: int, description: str, *, enabled: bool = True, fields: str = "") -> Iterator[_Bar]:
    """A rich progress bar with ``advance(label)``; a no-op object when ``enabled`` is false.

    ``fields`` is extra rich markup shown after the bar, e.g. ``"best {task.fields[best]:.4g}"``.
    """
    if not enabled:
        yield _Bar(None, None)
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    cols = [
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.fields[status]}"),
    ]
    if fields:
        cols.append(TextColumn(fields))
    with Progress(*cols, transient=False) as p:
        task = p.add_task(description, total=total, status="")
        yield _Bar(p, task)


@contextlib.contextmanager
def phase(description: str, *, enabled: bool = True) -> Iterator[None]:
    """A spinner with the elapsed time for one phase of unknown length (no-op when disabled)."""
    if not enabled:
        yield
        return
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), transient=False) as p:
        task = p.add_task(description, total=1)
        yield
        p.update(task, completed=1)
