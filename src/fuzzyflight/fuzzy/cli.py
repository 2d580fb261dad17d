"""``fuzzyflight fis show FILE``, ``fuzzyflight fis eval FILE [--input CSV | --grid]`` and
``fuzzyflight fis fit DATA.csv --fis START --out FIT.fis``: the handlers
(the main CLI, :mod:`fuzzyflight.cli`, defines their arguments and imports this module only to run them).
FILE is a ``.fis``/``.toml`` path, the name of a built-in system (``tipping``) or of a system a
plugin registered (``afflc_gamma``, from the quadrotor-position plugin).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from fuzzyflight.core.errors import ConfigError


def _load(spec: str):
    from ._io import builtin_names, load, load_builtin

    if Path(spec).suffix.lower() in (".fis", ".toml") or Path(spec).exists():
        return load(spec)
    if spec in builtin_names():
        return load_builtin(spec)
    from fuzzyflight.core import registry

    if spec in registry.fuzzy_system_names():
        return load(Path(str(registry.fuzzy_system_file(spec))))
    return load(spec)  # raises "no such file"


def _summary(fis) -> str:
    from ._io import format_rule
    from ._sugeno import SugenoSystem

    sug = isinstance(fis, SugenoSystem)
    lines = [
        f"{fis.name}: {'Sugeno' if sug else 'Mamdani'} system, {len(fis.inputs)} input(s), "
        f"{len(fis.outputs)} output(s), {len(fis.rules)} rule(s)"
    ]
    if sug:
        lines.append(f"  and={fis.and_method} or={fis.or_method} defuzz={fis.defuzz_method} empty={fis.empty}")
    else:
        lines.append(
            f"  and={fis.and_method} or={fis.or_method} imp={fis.imp_method} agg={fis.agg_method} "
            f"defuzz={fis.defuzz_method} convention={fis.convention} n_points={fis.n_points} empty={fis.empty}"
        )
    for role, vs in (("input", fis.inputs), ("output", fis.outputs)):
        for v in vs:
            lo, hi = (float(r) for r in np.asarray(v.range))
            terms = ", ".join(
                f"{t}={m.kind}{[float(p) for p in np.asarray(m.params)]}" for t, m in zip(v.term_names, v.terms)
            )
            lines.append(f"  {role} {v.name} [{lo:g}, {hi:g}]: {terms}")
    for r, w in zip(fis.rules, np.asarray(fis.weights)):
        lines.append(f"  {format_rule(r, fis.inputs, fis.outputs, float(w))}")
    return "\n".join(lines)


def _plot_path(path: str) -> Path:
    """A PNG path for ``--plot`` whose folder exists (checked before any work)."""
    p = Path(path)
    if p.suffix.lower() != ".png":
        raise ConfigError("--plot needs a .png file name", source=path)
    if p.is_dir() or not p.parent.is_dir():
        raise ConfigError("--plot: not a file in an existing folder", source=path)
    return p


def show(args) -> int:
    """``fis show``: print a summary (and, with ``--plot``, the membership functions)."""
    from ._plot import plot_memberships

    if args.plot:
        _plot_path(args.plot)
    fis = _load(args.file)
    print(_summary(fis))
    if args.plot:
        out = _plot_path(args.plot)
        plot_memberships(fis, out)
        print(f"membership plot: {out}")
    return 0


def _read_csv(path: str, fis):
    return _read_columns(path, list(fis.input_names), "input")


def _read_columns(path: str, names: list[str], what: str):
    """The columns ``names`` of a CSV (by header, or the first ``len(names)`` bare numeric columns)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("no such file", source=str(p))
    from ..core.tomlio import read_text

    text = read_text(p, "CSV file")
    rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    if not rows:
        raise ConfigError("empty CSV", source=str(p))
    header = [c.strip() for c in rows[0]]
    try:
        [float(c) for c in header]
        body, cols = rows, list(range(len(names)))
    except ValueError:
        missing = [n for n in names if n not in header]
        if missing:
            raise ConfigError(
                f"CSV header lacks {what} column(s) {missing}; header is {header}", source=str(p)
            ) from None
        body, cols = rows[1:], [header.index(n) for n in names]
    try:
        X = np.array([[float(r[c]) for c in cols] for r in body], dtype=float)
    except (ValueError, IndexError) as exc:
        raise ConfigError(f"CSV rows must hold {len(names)} numbers ({', '.join(names)})", source=str(p)) from exc
    if X.shape[0] == 0:
        raise ConfigError("CSV has a header but no rows", source=str(p))
    if not np.all(np.isfinite(X)):
        raise ConfigError("CSV holds non-finite values (nan/inf)", source=str(p))
    return X


def fit(args) -> int:
    """``fis fit DATA.csv --fis START --out FIT.fis``: ANFIS hybrid learning or Adam, with a check split."""
    from ._fit import fit as fit_system

    out = Path(args.out)
    if out.suffix.lower() not in (".fis", ".toml"):
        raise ConfigError("--out needs a .fis or .toml file name", source=args.out)
    if out.is_dir() or not out.parent.is_dir():
        raise ConfigError("--out: not a file in an existing folder", source=args.out)
    if args.plot:
        _plot_path(args.plot)
    if not 0.0 <= args.check_fraction < 1.0:
        raise ConfigError(f"--check-fraction must be in [0, 1), got {args.check_fraction}")
    start = _load(args.fis)
    names = list(start.input_names) + list(start.output_names)
    data = _read_columns(args.data, names, "input/output")
    n_in = len(start.inputs)
    n_check = int(round(args.check_fraction * data.shape[0]))
    if n_check and data.shape[0] - n_check < 1:
        raise ConfigError(f"--check-fraction {args.check_fraction} leaves no training rows", source=args.data)
    train, check = data[: data.shape[0] - n_check], data[data.shape[0] - n_check :]
    kw = dict(X_check=check[:, :n_in], y_check=check[:, n_in:]) if n_check else {}
    res = fit_system(
        start,
        train[:, :n_in],
        train[:, n_in:],
        method=args.method,
        epochs=args.epochs,
        learning_rate=args.learning_rate,
        patience=args.patience,
        **kw,
    )
    from ._io import save

    save(res.fis, out)
    h = res.history
    b = h.iloc[res.best_epoch]
    line = (
        f"{res.method}: {len(train)} training rows, {n_check} checking rows, {len(h) - 1} epochs "
        f"({res.wall_time:.1f} s); kept epoch {res.best_epoch}: training RMSE "
        f"{h['train_rmse'].iloc[0]:.6g} -> {b['train_rmse']:.6g}"
    )
    if n_check:
        line += f", checking RMSE {h['check_rmse'].iloc[0]:.6g} -> {b['check_rmse']:.6g}"
    print(line)
    print(f"fitted system: {out}")
    if args.plot:
        print(f"learning curves: {res.plot(_plot_path(args.plot))}")
    return 0


def evaluate(args) -> int:
    """``fis eval``: evaluate on CSV inputs or a grid, write CSV."""
    from ._plot import grid_inputs, plot_control
    from ._system import evaluate

    if args.n < 2:
        raise ConfigError(f"--n must be >= 2 grid points, got {args.n}")
    if args.plot and not args.grid:
        raise ConfigError("--plot needs --grid (the control curve/surface is drawn on the grid)")
    if args.plot:
        _plot_path(args.plot)
    if args.output and (Path(args.output).is_dir() or not Path(args.output).parent.is_dir()):
        raise ConfigError("--output: not a file in an existing folder", source=args.output)
    fis = _load(args.file)
    if args.grid:
        _, X = grid_inputs(fis, args.n)
    elif args.input:
        X = _read_csv(args.input, fis)
    else:
        raise ConfigError("give --input CSV or --grid")
    Y = np.asarray(evaluate(fis, X))
    out = open(args.output, "w", newline="") if args.output else sys.stdout
    try:
        w = csv.writer(out)
        w.writerow(list(fis.input_names) + list(fis.output_names))
        for x, y in zip(X, Y):
            w.writerow([repr(float(v)) for v in x] + [repr(float(v)) for v in y])
    finally:
        if args.output:
            out.close()
    if args.grid and args.plot:
        p = _plot_path(args.plot)
        plot_control(fis, p, args.n)
        print(f"control {'curve' if len(fis.inputs) == 1 else 'surface'}: {p}", file=sys.stderr)
    return 0
