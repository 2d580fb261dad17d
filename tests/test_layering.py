"""The layering of the package: no private name is imported across packages, and the import
contracts of ``pyproject.toml`` (``[tool.importlinter]``: the core knows no vehicle, no command line
and no orchestration; the generic blocks know no vehicle; no vehicle knows another) hold."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def package_of(module: str) -> str:
    """The package that owns ``module``: ``fuzzyflight.X``, or ``fuzzyflight.quadrotor.Y`` (each
    vehicle of the quadrotor family is its own plugin); a top-level module is its own package."""
    parts = module.split(".")
    return ".".join(parts[:3] if len(parts) > 2 and parts[1] == "quadrotor" else parts[:2])


def _private(dotted: str) -> str | None:
    """The owner (dotted module path) of the first private segment of ``dotted``, or None."""
    segs = dotted.split(".")
    for i, s in enumerate(segs):
        if s.startswith("_") and not s.startswith("__"):
            return ".".join(segs[:i])
    return None


def _module_name(path: Path, src: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def private_imports(src: Path) -> list[str]:
    """Every ``from X import _name``, ``import X._m`` and ``X._name`` (X an imported module) under
    ``src`` that reaches a private name of another package, as ``module:line: name``."""
    found = []
    for path in sorted(src.rglob("*.py")):
        module, is_pkg = _module_name(path, src)
        here = package_of(module)
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        bound: dict[str, str] = {}  # local name -> the fuzzyflight module or object it is bound to
        uses: list[tuple[int, str]] = []
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = module.split(".") if is_pkg else module.split(".")[:-1]
                    base = base[: len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                for a in node.names:
                    bound[a.asname or a.name] = f"{target}.{a.name}"
                    uses.append((node.lineno, f"{target}.{a.name}"))
            elif isinstance(node, ast.Import):
                for a in node.names:
                    uses.append((node.lineno, a.name))
                    if a.asname:
                        bound[a.asname] = a.name
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in bound:
                uses.append((node.lineno, f"{bound[node.value.id]}.{node.attr}"))
        for line, dotted in uses:
            owner = _private(dotted) if dotted.startswith("fuzzyflight.") else None
            if owner is not None and package_of(owner + ".m") != here and not here.startswith(owner):
                found.append(f"{module}:{line}: {dotted}")
    return sorted(set(found))


def test_the_scan_finds_each_form_of_private_import(tmp_path):
    pkg = tmp_path / "fuzzyflight"
    (pkg / "core").mkdir(parents=True)
    (pkg / "tuning").mkdir()
    for f in (pkg / "__init__.py", pkg / "core" / "__init__.py", pkg / "tuning" / "__init__.py"):
        f.write_text("")
    (pkg / "core" / "sim.py").write_text("def _keys(): ...\ndef keys(): ...\n")
    (pkg / "core" / "_impl.py").write_text("x = 1\n")
    (pkg / "core" / "user.py").write_text("from .sim import _keys\nfrom . import _impl\n")  # inside core: fine
    (pkg / "tuning" / "a.py").write_text("from ..core.sim import _keys, keys\n")
    (pkg / "tuning" / "b.py").write_text("from fuzzyflight.core import sim\n\nsim._keys()\nsim.keys()\n")
    (pkg / "tuning" / "c.py").write_text("import fuzzyflight.core._impl\nfrom fuzzyflight.core._impl import x\n")
    assert private_imports(tmp_path) == [
        "fuzzyflight.tuning.a:1: fuzzyflight.core.sim._keys",
        "fuzzyflight.tuning.b:3: fuzzyflight.core.sim._keys",
        "fuzzyflight.tuning.c:1: fuzzyflight.core._impl",
        "fuzzyflight.tuning.c:2: fuzzyflight.core._impl.x",
    ]


def test_no_private_name_is_imported_across_packages():
    assert private_imports(SRC) == []


def test_the_import_contracts_hold():
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.fail("lint-imports is not installed (pip install -e '.[test]')")
    p = subprocess.run([exe, str(ROOT / "pyproject.toml")], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "0 broken" in p.stdout
