"""The inputs of a scenario run checked before anything is compiled: scenario overrides
(``--set``, ``--duration``), gains files, figure formats and the results folder."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..core import registry as _registry
from ..core.errors import ConfigError

if TYPE_CHECKING:
    from ..scenarios import Scenario


def load_gains(path: str | Path) -> dict[str, dict]:
    """Read and check a gains file: TOML with one ``[controller.NAME]`` table per controller
    (the format ``fuzzyflight tune`` writes).

    Every error names the gains file: unknown controllers, unknown gains, values of the wrong
    type, shape or range.
    """
    from ..core import tomlio as _toml

    src = str(path)
    data = _toml.read(path, "gains file")
    extra = sorted(set(data) - {"controller", "meta"})
    if extra:
        raise ConfigError(
            "unknown key (expected [controller.NAME] tables and an optional [meta])", source=src, key=extra[0]
        )
    ctrl = data.get("controller", {})
    if not isinstance(ctrl, dict) or not all(isinstance(v, dict) for v in ctrl.values()):
        raise ConfigError("expected [controller.NAME] tables of gains", source=src, key="controller")
    if not ctrl:
        raise ConfigError("no [controller.NAME] table: the file sets no gains", source=src)
    for name, values in ctrl.items():
        info = _registry.controller(name, source=src, key=f"controller.{name}").parameters()
        for k, v in values.items():
            if k not in info:
                raise ConfigError(
                    unknown_name(k, list(info), "gain", f" for controller {name!r}"),
                    source=src,
                    key=f"controller.{name}.{k}",
                )
            info[k].check(v, source=src, key=f"controller.{name}.{k}")
    return ctrl


def unknown_name(name: str, known: list[str], what: str, where: str = "") -> str:
    import difflib

    close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]!r}? " if close else ""
    return f"unknown {what} {name!r}{where}; {hint}accepted: {', '.join(known) or '(none)'}"


#: name prefix of what ``write_results`` writes before putting it in place (and of its write probe)
PARTIAL = ".fuzzyflight-partial-"
MANIFEST = "manifest.json"


def previous_results(out: str | Path) -> list[Path] | None:
    """The files of the results folder ``out`` as its ``manifest.json`` lists them (paths relative
    to ``out``, the manifest last), or ``None`` if ``out`` holds no fuzzyflight manifest (none, not
    JSON, no ``files`` list, or a listed path that leaves the folder)."""
    f = Path(out) / MANIFEST
    try:
        data = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, list) or not all(isinstance(p, str) and p for p in files):
        return None
    listed = [Path(p) for p in files]
    if any(p.is_absolute() or ".." in p.parts for p in listed):
        return None
    return [p for p in dict.fromkeys(listed) if p != Path(MANIFEST)] + [Path(MANIFEST)]


def _entries(folder: Path) -> list[Path]:
    """What ``folder`` holds, without the leftovers of an interrupted write of this tool."""
    return [p for p in folder.iterdir() if not p.name.startswith(PARTIAL)]


def check_output_folder(out: str | Path, *, results: bool = True) -> Path:
    """Raise :class:`ConfigError` unless ``out`` can be a results folder (call before simulating).

    It must not exist yet, be empty, or hold a previous results folder: a ``manifest.json`` that
    lists its files (:func:`write_results` then replaces those files and keeps every other one).
    The folder, or its nearest existing ancestor, must let a folder be created in it: a real
    probe (a temporary folder made and removed there), so that ``/proc/x`` or a read-only disk is
    refused before anything is simulated. With ``results=False`` (folders other commands write
    into), only the probe is made.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError("exists and is not a folder; give a folder for the results", source=str(out))
    if results and out.is_dir() and _entries(out) and previous_results(out) is None:
        raise ConfigError(
            "is a non-empty folder that holds no fuzzyflight results (no manifest.json listing its "
            "files); refusing to write into it (nothing is deleted), give an empty or new folder "
            "as --out",
            source=str(out),
        )
    anc = out
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise ConfigError(f"cannot create the results folder: {anc} is a file", source=str(out))
    try:
        os.rmdir(tempfile.mkdtemp(prefix=PARTIAL, dir=anc))
    except OSError as e:
        raise ConfigError(f"cannot create a folder in {anc}: {e.strerror or e}", source=str(out)) from None
    return out


#: Figure formats ``write_results`` can write.
FORMATS = ("png", "svg", "pdf")


def check_formats(formats: str | Iterable[str], dpi: int) -> tuple[str, ...]:
    """Validated figure formats (``"png,svg"`` or a list) and resolution."""
    items = [f.strip().lower() for f in (formats.split(",") if isinstance(formats, str) else formats)]
    if not items or not all(items):
        raise ConfigError(f"--formats needs comma-separated formats out of {', '.join(FORMATS)}, got {formats!r}")
    bad = [f for f in items if f not in FORMATS]
    if bad:
        raise ConfigError(f"unknown figure format(s) {', '.join(bad)}; known: {', '.join(FORMATS)}")
    if not (isinstance(dpi, int) and 30 <= dpi <= 1200):
        raise ConfigError(f"--dpi must be an integer in [30, 1200], got {dpi!r}")
    return tuple(dict.fromkeys(items))


def scenario_with(sc: "Scenario", sets: Iterable[str] = (), duration: float | None = None) -> "Scenario":
    """``sc`` with ``--set KEY=VALUE`` items and ``--duration`` applied, validated as a scenario
    file is (nothing is compiled).

    ``KEY`` is a dotted key of the scenario's TOML (``time.dt``, ``plant.params.m``,
    ``controller.afflc.gamma``, ``noise.z``, ``events.0.t``: a number indexes an array of tables);
    ``VALUE`` is a TOML value (``0.5``, ``[1, 2]``, ``true``, ``"x"``) or a bare string.
    ``duration`` [s] is ``time.duration``. Errors name the key; the scenario's source names the
    overrides, so that its results folder records them.
    """
    from ..core import tomlio as _toml
    from ..scenarios import from_dict

    items = [str(s) for s in sets] + ([] if duration is None else [f"time.duration={duration!r}"])
    if not items:
        return sc
    if duration is not None and not (isinstance(duration, (int, float)) and duration > 0 and duration < float("inf")):
        raise ConfigError(f"--duration must be a number of seconds > 0, got {duration!r}")
    data = _toml.drop_none(sc.resolved())
    for item in items:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key or not all(key.split(".")):
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE with a dotted KEY (e.g. time.duration=10)")
        _set_key(data, key, set_value(text.strip()), item)
    return from_dict(data, source=f"{sc.source} with {' '.join('--set ' + i for i in items)}")


def check_sets_reach(sets: Iterable[str], controllers: Iterable[str]) -> None:
    """Refuse a ``--set controller.NAME....`` for a controller the run does not fly: its value
    would have no effect."""
    names = list(controllers)
    for item in sets:
        parts = str(item).partition("=")[0].strip().split(".")
        if len(parts) >= 2 and parts[0] == "controller" and parts[1] not in names:
            raise ConfigError(
                f"--set {item!r}: controller {parts[1]!r} is not run here (controllers: {', '.join(names)}), so the "
                "value would have no effect; add it with --controllers or drop the --set"
            )


def set_value(text: str) -> Any:
    """A ``--set`` value: a TOML value (``2``, ``0.5``, ``[1, 2]``, ``true``, ``"x"``) or a bare string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _set_key(data: dict, key: str, value, item: str) -> None:
    """``data`` at dotted ``key`` set to ``value`` (tables made where missing)."""
    node = data
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        where = ".".join(parts[: i + 1])
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ConfigError(f"--set {item!r}: {where!r} is not an entry of a list of {len(node)}")
            node = node[int(part)]
        elif isinstance(node, dict):
            node = node.setdefault(part, {})
        else:
            raise ConfigError(f"--set {item!r}: {'.'.join(parts[:i])!r} is a value, not a table")
    last = parts[-1]
    if isinstance(node, list):
        if not last.isdigit() or int(last) >= len(node):
            raise ConfigError(f"--set {item!r}: {key!r} is not an entry of a list of {len(node)}")
        node[int(last)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ConfigError(f"--set {item!r}: {'.'.join(parts[:-1])!r} is a value, not a table")
