"""The documentation site builds with `mkdocs build --strict` (every link and reference resolves),
its command-line reference holds every subcommand the parser has, and its API page every public
name of the top-level package."""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import subprocess
import sys
from html import unescape
from pathlib import Path

import pytest

import fuzzyflight as ff
from fuzzyflight.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]


def _hook():
    spec = importlib.util.spec_from_file_location("docs_hook", ROOT / "docs" / "_hooks" / "generated.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _commands(parser: argparse.ArgumentParser, path: str) -> list[tuple[str, argparse.ArgumentParser]]:
    out = [(path, parser)]
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, p in a.choices.items():
                out += _commands(p, f"{path} {name}")
    return out


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    p = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "WARNING" not in p.stderr, p.stderr
    return out


def test_cli_reference_lists_every_subcommand_and_option(site):
    html = unescape((site / "cli" / "index.html").read_text(encoding="utf-8"))
    text = re.sub(r"<[^>]+>", "", html)
    for path, parser in _commands(build_parser(), "fuzzyflight"):
        assert path in text, path
        for a in parser._actions:
            for opt in a.option_strings:
                if opt.startswith("--"):
                    assert opt in text, (path, opt)


def test_cli_reference_is_the_parser_walked():
    md = _hook().cli_markdown()
    parser = build_parser()
    run = next(p for path, p in _commands(parser, "fuzzyflight") if path == "fuzzyflight run")
    formats = next(a for a in run._actions if "--formats" in a.option_strings)
    assert " ".join(formats.help.split()) in md  # the help text as the parser has it
    headings = re.findall(r"^#+ `(fuzzyflight[^`]*)`", md, flags=re.M)
    assert headings == [path for path, _ in _commands(parser, "fuzzyflight")]


def test_api_reference_documents_every_public_name(site):
    html = (site / "api" / "index.html").read_text(encoding="utf-8")
    ids = set(re.findall(r'id="(fuzzyflight\.[\w.]+)"', html))
    hook = _hook()
    for name in ff.__all__:
        if name == "__version__":
            continue
        assert hook._defined_at("fuzzyflight", name) in ids, name


def test_every_page_of_the_nav_is_built(site):
    nav = re.findall(r":\s*([\w-]+)\.md\s*$", (ROOT / "mkdocs.yml").read_text(), flags=re.M)
    assert {"index", "quickstart", "concepts", "seed000", "seed001", "seed002", "cli", "api"} <= set(nav)
    for page in nav:
        built = site / ("index.html" if page == "index" else f"{page}/index.html")
        assert built.is_file(), page
