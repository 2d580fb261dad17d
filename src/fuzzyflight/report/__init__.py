"""Figures and the self-contained HTML report of a results folder."""

from .figures import FIGURE_HOOKS, default_figures, plot_signals, register_figures
from .html import html_page, render_report

__all__ = ["FIGURE_HOOKS", "default_figures", "plot_signals", "register_figures", "html_page", "render_report"]
