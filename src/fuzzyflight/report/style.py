"""One visual style for every figure (generic and vehicle figures alike).

Controllers get one colour each, the same in every figure of a report: the known controllers
a fixed colour, others the next free colour of the palette in order of first appearance. The
palette is Okabe and Ito's colour-blind-safe set without black and grey, which are kept for
references (black, dashed) and event markers (grey, dotted), so a reference never looks like a
controller. Legends go outside the axes (above them), so they never cover data.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

#: Okabe–Ito colours (M. Okabe and K. Ito, "Color Universal Design", 2008), black and grey left out.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#882255")

#: Fixed colours of the controllers that ship with fuzzyflight (stable across reports).
KNOWN = {
    "afflc": "#0072B2",
    "smc": "#D55E00",
    "flc": "#009E73",
    "aflc": "#CC79A7",
    "state-feedback": "#0072B2",
    "pd": "#D55E00",
}

#: The reference (desired) signal: black, dashed, drawn over the controllers.
REFERENCE = {"color": "black", "ls": (0, (5, 3)), "lw": 1.1, "zorder": 5}
#: True values an estimate is compared with (e.g. the true mass): black, dash-dotted.
TRUTH = {"color": "black", "ls": "-.", "lw": 1.1, "zorder": 5}
#: Event times (parameter steps): grey, dotted.
EVENT = {"color": "0.55", "ls": ":", "lw": 0.9, "zorder": 0}

#: matplotlib settings of every figure (sizes in points; PNG resolution is set when saving).
RC = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "lines.linewidth": 1.2,
    "path.simplify": True,
    "path.simplify_threshold": 0.5,
    "agg.path.chunksize": 10000,
    "savefig.bbox": "standard",
    "svg.fonttype": "none",
    "svg.hashsalt": "fuzzyflight",  # the SVG element ids from the content only: the same run, the same file
    "pdf.fonttype": 42,
}


class Colours:
    """Controller name → colour, consistent within one report."""

    def __init__(self, names: list[str] | tuple[str, ...] = ()):
        self._map: dict[str, str] = {}
        for n in sorted(names, key=lambda n: n not in KNOWN):  # known names keep their colours
            self(n)

    def __call__(self, name: str) -> str:
        if name not in self._map:
            used = set(self._map.values())
            fixed = KNOWN.get(name)
            free = [c for c in PALETTE if c not in used]
            if fixed is not None and fixed not in used:
                self._map[name] = fixed
            else:
                self._map[name] = free[0] if free else PALETTE[len(self._map) % len(PALETTE)]
        return self._map[name]

    def line(self, name: str, **kw) -> dict:
        """Keyword arguments of ``plot`` for a controller's line."""
        return {"color": self(name), "label": name, **kw}


@contextmanager
def figure_style() -> Iterator[None]:
    """The rc settings of :data:`RC` (and the Agg backend) while drawing and while saving (the
    ``savefig``, ``svg`` and ``pdf`` settings are read when a figure is saved)."""
    import matplotlib
    from cycler import cycler

    matplotlib.use("Agg")  # pyplot is not needed here: a hook that draws later returns before it loads
    with matplotlib.rc_context({**RC, "axes.prop_cycle": cycler(color=PALETTE)}):  # other lines: the same palette
        yield


def new_figure(**kwargs):
    """A :class:`~matplotlib.figure.Figure` outside pyplot (``kwargs``: its ``figsize`` etc.).

    The report's figures never need pyplot: importing it takes 0.2 s (its backend machinery),
    in each process that draws; such a figure needs no ``plt.close`` either, it is freed with
    its last reference. ``savefig`` renders it with Agg (PNG) or the SVG and PDF backends."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


#: Fixed figure margins [in] (left, right, bottom; top without and with a legend row). A fixed
#: layout instead of matplotlib's constrained layout: that solver cost ≈ 40 % of saving a figure.
MARGINS = {"left": 0.8, "right": 0.2, "bottom": 0.55, "top": 0.2, "top_legend": 0.5}


def fixed_layout(
    fig, *, legend: bool = False, top: float | None = None, wspace: float = 0.3, hspace: float = 0.25
) -> None:
    """Place the axes of ``fig`` with the fixed :data:`MARGINS` (room for a legend row on top)."""
    w, h = fig.get_size_inches()
    t = top if top is not None else MARGINS["top_legend" if legend else "top"]
    fig.subplots_adjust(
        left=MARGINS["left"] / w,
        right=1 - MARGINS["right"] / w,
        bottom=MARGINS["bottom"] / h,
        top=1 - t / h,
        wspace=wspace,
        hspace=hspace,
    )


def legend_above(fig, axes, ncol: int | None = None) -> None:
    """One legend for the figure, above the top axes (outside the data area)."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels and not lab.startswith("_"):
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1.0), ncol=ncol or min(len(labels), 5))
    fixed_layout(fig, legend=bool(handles))
