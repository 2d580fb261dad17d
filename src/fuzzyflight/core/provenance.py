"""Provenance written into every results folder and campaign store: package versions and the
git state of the checkout fuzzyflight runs from."""

from __future__ import annotations

import importlib.metadata as _md
import sys
from pathlib import Path

from .. import __version__

__all__ = ["versions", "git_state"]


def versions() -> dict[str, str]:
    """Versions of Python, fuzzyflight and the packages its results depend on."""
    out = {"fuzzyflight": __version__, "python": sys.version.split()[0]}
    for pkg in ("jax", "jaxlib", "numpy", "scipy", "pandas", "pyarrow", "matplotlib", "pydantic", "rich"):
        try:
            out[pkg] = _md.version(pkg)
        except _md.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def git_state() -> dict[str, object] | None:
    """Commit (and whether the tree has changes) of the checkout fuzzyflight runs from, if any."""
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        if commit.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit.stdout.strip(), "dirty": bool(dirty.stdout.strip())}
