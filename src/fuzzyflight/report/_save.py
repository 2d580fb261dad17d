"""Saving many figures at once: rendered in worker processes, one per core.

Rendering (Agg) and PNG encoding are pure Python/C work that holds the GIL, so threads do not
help; a figure is pickled (matplotlib supports it) and rendered by a freshly spawned worker that
imports only matplotlib. Spawned, not forked: the parent runs JAX's threads, and forking a
multithreaded process is unsafe. With one core, few figures, or a figure that cannot be
pickled, the figures are saved in this process.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path
from typing import Mapping

__all__ = ["save_figures"]

#: Below this many figure files, starting workers costs more than it saves.
MIN_PARALLEL = 6


def metadata(fmt: str) -> dict:
    """Reproducible files: no creation date (SVG/PDF embed one by default)."""
    return {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(fmt, {})


def _save_one(blob: bytes, paths: Mapping[str, str], dpi: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = pickle.loads(blob)
    for fmt, path in paths.items():
        fig.savefig(path, dpi=dpi, metadata=metadata(fmt))
    plt.close(fig)


def save_figures(figures: Mapping[str, object], paths: Mapping[str, Mapping[str, Path]], dpi: int, *,
                 workers: int | None = None, done=None) -> None:
    """Save each figure ``figures[name]`` to every ``paths[name][fmt]`` and close it.

    Parameters
    ----------
    figures
        ``{name: matplotlib Figure}``.
    paths
        ``{name: {format: path}}``.
    dpi
        Raster resolution.
    workers
        Worker processes (default: one per core, at most one per figure).
    done
        Called with each figure's name when it has been written (progress).
    """
    import matplotlib.pyplot as plt

    names = list(figures)
    n_files = sum(len(paths[n]) for n in names)
    workers = min(len(names), workers or os.cpu_count() or 1)
    blobs = {}
    if workers > 1 and n_files >= MIN_PARALLEL:
        try:
            blobs = {n: pickle.dumps(figures[n]) for n in names}
        except Exception:  # an artist that cannot be pickled: save everything here
            blobs = {}
    if blobs:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {pool.submit(_save_one, blobs[n], {f: str(p) for f, p in paths[n].items()}, dpi): n
                       for n in names}
            for fut in as_completed(futures):
                fut.result()
                if done is not None:
                    done(futures[fut])
        for n in names:
            plt.close(figures[n])
        return
    for n in names:
        for fmt, path in paths[n].items():
            figures[n].savefig(path, dpi=dpi, metadata=metadata(fmt))
        plt.close(figures[n])
        if done is not None:
            done(n)
