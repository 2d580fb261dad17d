"""MkDocs hook: the pages generated at build time from the code itself.

- ``cli.md``: every ``fuzzyflight`` subcommand, its usage and its arguments, walked from the
  argument parser (:func:`fuzzyflight.cli.build_parser`), so the reference cannot drift from the
  command;
- ``api.md``: a mkdocstrings block for every public name of the top-level package and of the
  public subpackages (their lazy ``_LAZY`` tables or ``__all__``), placed at the module that
  defines it.

Each page holds a marker (``<!-- cli-reference -->``, ``<!-- api-reference -->``) that this hook
replaces.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os

#: The public namespaces of the API page: (heading, package).
API_PACKAGES = (
    ("Top level (`import fuzzyflight as ff`)", "fuzzyflight"),
    ("Results folders (`fuzzyflight.results_io`)", "fuzzyflight.results_io"),
    ("Experiments and `run` (`fuzzyflight.experiments`)", "fuzzyflight.experiments"),
    ("Campaigns (`fuzzyflight.campaign`)", "fuzzyflight.campaign"),
    ("Reproducing the papers (`fuzzyflight.reproduce`)", "fuzzyflight.reproduce"),
)


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _argument_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = []
    for a in parser._actions:
        if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if a.option_strings:
            name = ", ".join(f"`{s}`" for s in a.option_strings)
            if a.nargs != 0:
                name += f" `{a.metavar or (a.dest.upper())}`"
        else:
            name = f"`{a.metavar or a.dest}`" + (" …" if a.nargs in ("+", "*") else "")
        choices = f" (one of {', '.join(map(str, a.choices))})" if a.choices else ""
        default = "" if a.default in (None, False, [], argparse.SUPPRESS) or not a.option_strings else f"`{a.default}`"
        rows.append(f"| {name} | {default} | {_cell((a.help or '') + choices)} |")
    return rows


def _subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            helps = {c.dest: c.help for c in a._choices_actions}
            return [(name, helps.get(name) or "", p) for name, p in a.choices.items()]
    return []


def cli_markdown(parser: argparse.ArgumentParser | None = None) -> str:
    """The command-line reference as Markdown: one section per (sub)command."""
    if parser is None:
        from fuzzyflight.cli import build_parser

        parser = build_parser()
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps the usage lines at the terminal width
    try:
        out: list[str] = []

        def section(path: str, summary: str, p: argparse.ArgumentParser, level: int) -> None:
            out.append(f"{'#' * level} `{path}`\n")
            text = p.description or summary
            if text:
                out.append(_cell(text) + "\n")
            out.append("```text\n" + p.format_usage().removeprefix("usage: ").strip() + "\n```\n")
            rows = _argument_rows(p)
            if rows:
                out.append("| argument | default | description |\n|---|---|---|\n" + "\n".join(rows) + "\n")
            if p.epilog:
                out.append(_cell(p.epilog) + "\n")
            for name, help_, sp in _subcommands(p):
                section(f"{path} {name}", help_, sp, min(level + 1, 4))

        section(parser.prog, "", parser, 2)
        return "\n".join(out)
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def _public_names(package: str) -> list[str]:
    mod = importlib.import_module(package)
    table = getattr(mod, "_LAZY", None)
    names = list(table) if table is not None else list(getattr(mod, "__all__", []))
    return [n for n in names if not n.startswith("_") and n != "__version__"]


def _defined_at(package: str, name: str) -> str:
    """The dotted path of the definition of ``package.name`` (where mkdocstrings finds it)."""
    obj = getattr(importlib.import_module(package), name)
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if module and qualname and module.startswith("fuzzyflight"):
        return f"{module}.{qualname}"
    table = getattr(importlib.import_module(package), "_LAZY", {})
    if name in table:
        rel, attr = table[name]
        return f"{importlib.util.resolve_name(rel, package)}.{attr}"
    return f"{package}.{name}"


def api_markdown() -> str:
    """The API reference as Markdown: a mkdocstrings block per public name."""
    out = []
    seen: set[str] = set()
    for heading, package in API_PACKAGES:
        out.append(f"## {heading}\n")
        for name in _public_names(package):
            path = _defined_at(package, name)
            if path in seen:  # documented under an earlier heading
                out.append(f"- `{package}.{name}`: see `{path}` above.\n")
                continue
            seen.add(path)
            out.append(f"::: {path}\n    options:\n      heading_level: 3\n      show_root_full_path: true\n")
    return "\n".join(out)


def on_page_markdown(markdown: str, page, config, files) -> str:
    if page.file.src_uri == "cli.md":
        return markdown.replace("<!-- cli-reference -->", cli_markdown())
    if page.file.src_uri == "api.md":
        return markdown.replace("<!-- api-reference -->", api_markdown())
    return markdown
