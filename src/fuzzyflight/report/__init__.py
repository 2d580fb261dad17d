"""Figures and the self-contained HTML report of a results folder."""

from .figures import default_figures, plot_signals
from .html import html_page, render_report

__all__ = ["default_figures", "plot_signals", "html_page", "render_report"]
