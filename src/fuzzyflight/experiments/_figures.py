"""The figures of a results folder, drawn and saved on two cores while the other files are written."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from ._result import RunResult


def draw_figures(result: RunResult, folder: Path, formats: tuple[str, ...], dpi: int, progress: bool) -> "FigureSaving":
    """Start drawing and saving every figure that applies, in ``formats`` (see :class:`FigureSaving`);
    the plant figures its hook draws at once are drawn here."""
    from ..core.progress import phase
    from ..report.figures import figure_drawers

    t0 = time.perf_counter()
    with phase("drawing figures", enabled=progress):
        made = figure_drawers(result)
    result.timings["draw_figures"] = time.perf_counter() - t0
    files = {name: ({f: folder / f"{name}.{f}" for f in formats}, caption) for name, (_, caption) in made.items()}
    return FigureSaving(made, files, dpi, progress)


class FigureSaving:
    """Figures being drawn and saved on two cores, while the caller writes the other result files.

    ``made`` is ``{name: (draw, caption)}`` (:func:`fuzzyflight.report.figures.figure_drawers`):
    each figure is drawn, saved and closed by whichever process takes it. A forked child starts
    at once; :meth:`finish` does the rest in this process and waits for the child. The two take
    the next figure from a pipe of figure numbers (whoever is free takes the next, so the shares
    balance themselves), and the child reports each figure it has saved on a second pipe: if it
    fails, nothing is lost, the figures it did not report are saved here. Agg rendering and PNG
    encoding hold the GIL, so threads do not help (≈ 10 % measured); a fork shares the results
    in memory without copying or pickling them. No fork where it is not available or not useful
    (one core, one figure, not Linux). The child touches only matplotlib and NumPy: JAX's fork
    warning is about its threads, which are idle here. The child ignores Ctrl-C (which the
    terminal sends to both): the parent, interrupted, ends it (:meth:`reap`)."""

    def __init__(self, made: dict, files: dict, dpi: int, progress: bool):
        self.made, self.files, self.dpi, self.progress = made, files, dpi, progress
        self.names = list(made)
        self.pid = 0
        self._todo = self._done = None
        if len(self.names) > 1 and sys.platform == "linux" and len(os.sched_getaffinity(0)) >= 2:
            self._fork()

    def _save(self, name: str) -> None:
        from ..report.style import figure_style

        with figure_style():
            fig = self.made[name][0]()
            for f, path in self.files[name][0].items():
                fig.savefig(path, dpi=self.dpi, metadata=_figure_metadata(f))
        if "matplotlib.pyplot" in sys.modules:  # a hook's pyplot figure (the report's own are not pyplot's)
            sys.modules["matplotlib.pyplot"].close(fig)

    def _take(self) -> int | None:
        """The next figure number nobody has taken (``None``: all taken)."""
        if self._todo is None:
            return None
        got = os.read(self._todo, 2)  # written at once, read two bytes at a time: atomic
        return int.from_bytes(got, "little") if len(got) == 2 else None

    def _fork(self) -> None:
        import warnings

        todo_r, todo_w = os.pipe()
        done_r, done_w = os.pipe()
        os.write(todo_w, b"".join(i.to_bytes(2, "little") for i in range(len(self.names))))
        os.close(todo_w)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            pid = os.fork()
        if pid == 0:  # the child: save until none is left, then leave without the parent's exit handlers
            code = 1
            try:
                import signal

                signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the parent, which ends the child
                os.close(done_r)
                self._todo = todo_r
                while (i := self._take()) is not None:
                    self._save(self.names[i])
                    os.write(done_w, i.to_bytes(2, "little"))
                code = 0
            finally:
                os._exit(code)
        os.close(done_w)
        self.pid, self._todo, self._done = pid, todo_r, done_r

    def reap(self, *, kill: bool = False) -> None:
        """Wait for the child (if any, and not waited for yet); ``kill``: end it first (the
        parent was interrupted or failed: what the child would save is not wanted)."""
        if self.pid and self._todo is not None:
            if kill:
                import signal

                os.kill(self.pid, signal.SIGKILL)
            os.close(self._todo)
            self._todo = None
            os.waitpid(self.pid, 0)

    def finish(self) -> dict[str, tuple[dict[str, Path], str]]:
        """Save the figures left, wait for the child; ``{name: ({fmt: path}, caption)}``."""
        from ..core.progress import progress_bar

        with progress_bar(len(self.names), "saving figures", enabled=self.progress) as bar:
            saved: set[int] = set()
            if self.pid:
                while (i := self._take()) is not None:
                    self._save(self.names[i])
                    saved.add(i)
                    bar.advance(self.names[i])
                self.reap()
                theirs = b""
                while chunk := os.read(self._done, 4096):
                    theirs += chunk
                os.close(self._done)
                for j in range(0, len(theirs) - 1, 2):
                    i = int.from_bytes(theirs[j : j + 2], "little")
                    saved.add(i)
                    bar.advance(self.names[i])
            for i, name in enumerate(self.names):  # all of them without a child; what a failed child left
                if i not in saved:
                    self._save(name)
                    bar.advance(name)
        return self.files


def _figure_metadata(fmt: str) -> dict:
    """Reproducible files: no creation date (SVG/PDF embed one by default)."""
    return {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(fmt, {})
