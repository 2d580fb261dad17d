"""Reading and writing fuzzy systems: MATLAB ``.fis`` (type-1 Mamdani and Sugeno) and TOML.

``.fis`` layout follows the MATLAB Fuzzy Logic Toolbox text format (``writeFIS``/``readfis``):
``[System]``, ``[InputK]``, ``[OutputK]``, ``[Rules]`` sections; MF lines ``MFk='name':'type',[p…]``
with parameters in MATLAB order; rule lines ``a₁ … aₙ, c₁ … cₘ (w) : k`` (k = 1 AND, 2 OR; negative
index = NOT; 0 = absent).  Settings MATLAB does not store (convention, n_points, empty policy,
input clipping) are written as extra ``Fuzzyflight*`` keys in ``[System]`` only when they differ
from the defaults, so a default system is a plain MATLAB file and every file round-trips.
Numbers are written with ``repr`` (shortest round-tripping decimal), so round trips are lossless.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from fuzzyflight.core.errors import ConfigError, UnknownNameError

from ._mamdani import MamdaniSystem, mamdani
from ._sugeno import SugenoSystem, sugeno
from ._system import Rule, Variable, variable

_MAMDANI_DEFAULTS = dict(convention="discrete", n_points=101, empty="midpoint", clip_inputs=True)
_EXTRA_KEYS = {
    "FuzzyflightConvention": "convention",
    "FuzzyflightNumPoints": "n_points",
    "FuzzyflightEmpty": "empty",
    "FuzzyflightClipInputs": "clip_inputs",
}


def _num(v: float) -> str:
    f = float(v)
    return str(int(f)) if f.is_integer() and abs(f) < 1e15 else repr(f)


def format_rule(rule: Rule, inputs, outputs, weight: float | None = None) -> str:
    """Human-readable rule string accepted by :func:`~fuzzyflight.fuzzy.parse_rule`."""
    conn = f" {rule.connective} "
    ante = conn.join(
        f"{v.name} is {'not ' if a < 0 else ''}{v.term_names[abs(a) - 1]}"
        for v, a in zip(inputs, rule.antecedent)
        if a != 0
    )
    cons = ", ".join(
        f"{v.name} is {'not ' if c < 0 else ''}{v.term_names[abs(c) - 1]}"
        for v, c in zip(outputs, rule.consequent)
        if c != 0
    )
    w = rule.weight if weight is None else weight
    return f"if {ante} then {cons} ({_num(w)})"


# ----------------------------------------------------------------------------- dict form


def to_dict(s) -> dict:
    """Plain-data form (what the TOML file holds)."""
    kind = "sugeno" if isinstance(s, SugenoSystem) else "mamdani"
    system = {"name": s.name, "type": kind, "and_method": s.and_method, "or_method": s.or_method}
    if kind == "mamdani":
        system.update(
            imp_method=s.imp_method,
            agg_method=s.agg_method,
            defuzz_method=s.defuzz_method,
            convention=s.convention,
            n_points=s.n_points,
            empty=s.empty,
            clip_inputs=s.clip_inputs,
        )
    else:
        system.update(defuzz_method=s.defuzz_method, empty=s.empty, clip_inputs=s.clip_inputs)

    def var(v: Variable):
        return {
            "name": v.name,
            "range": [float(r) for r in np.asarray(v.range)],
            "terms": {
                t: {"type": mf.kind, "params": [float(p) for p in np.asarray(mf.params)]}
                for t, mf in zip(v.term_names, v.terms)
            },
        }

    w = np.asarray(s.weights)
    return {
        "system": system,
        "inputs": [var(v) for v in s.inputs],
        "outputs": [var(v) for v in s.outputs],
        "rules": [format_rule(r, s.inputs, s.outputs, float(wi)) for r, wi in zip(s.rules, w)],
    }


def from_dict(d: dict, source: str | None = None):
    """Build a system from :func:`to_dict` data, with errors naming ``source`` and the key."""
    if not isinstance(d, dict) or "system" not in d:
        raise ConfigError("missing [system] table", source=source, key="system")
    sysd = dict(d["system"])
    kind = sysd.pop("type", "mamdani")
    if kind not in ("mamdani", "sugeno"):
        raise UnknownNameError("system type", str(kind), ["mamdani", "sugeno"], source=source, key="system.type")
    name = sysd.pop("name", Path(source).stem if source else "fis")
    allowed = (
        {
            "and_method",
            "or_method",
            "imp_method",
            "agg_method",
            "defuzz_method",
            "convention",
            "n_points",
            "empty",
            "clip_inputs",
        }
        if kind == "mamdani"
        else {"and_method", "or_method", "defuzz_method", "empty", "clip_inputs"}
    )
    for k in sysd:
        if k not in allowed:
            raise UnknownNameError("system setting", k, sorted(allowed), source=source, key=f"system.{k}")

    def vars_(key, sugeno_output=False, n_in=0):
        items = d.get(key)
        if not isinstance(items, list) or not items:
            raise ConfigError(f"expected a non-empty array of tables [[{key}]]", source=source, key=key)
        out = []
        for i, v in enumerate(items):
            k = f"{key}[{i}]"
            for req in ("name", "range", "terms"):
                if req not in v:
                    raise ConfigError(f"missing key {req!r}", source=source, key=f"{k}.{req}")
            if not isinstance(v["terms"], dict):
                raise ConfigError("terms must be a table of {type, params}", source=source, key=f"{k}.terms")
            terms = []
            for t, spec in v["terms"].items():
                if not isinstance(spec, dict) or "type" not in spec or "params" not in spec:
                    raise ConfigError("term must be {type = ..., params = [...]}", source=source, key=f"{k}.terms.{t}")
                terms.append((t, spec["type"], spec["params"]))
            out.append(
                variable(
                    v["name"],
                    v["range"],
                    terms,
                    source=source,
                    key=f"{k} ({v['name']})",
                    sugeno_output=sugeno_output,
                    n_inputs=n_in,
                )
            )
        return out

    ins = vars_("inputs")
    outs = vars_("outputs", kind == "sugeno", len(ins))
    rules = d.get("rules")
    if not isinstance(rules, list) or not rules:
        raise ConfigError("expected a non-empty array of rule strings", source=source, key="rules")
    build = mamdani if kind == "mamdani" else sugeno
    return build(ins, outs, rules, name=name, source=source, **sysd)


def to_toml(s) -> str:
    """TOML text of a system (lossless: floats are written in shortest round-trip form)."""
    return tomli_w.dumps(to_dict(s))


def from_toml(text: str, source: str | None = None):
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"invalid TOML: {exc}", source=source) from exc
    return from_dict(d, source)


# ----------------------------------------------------------------------------- .fis


def to_fis(s) -> str:
    """MATLAB ``.fis`` text of a type-1 Mamdani or Sugeno system."""
    sug = isinstance(s, SugenoSystem)
    L = [
        "[System]",
        f"Name='{s.name}'",
        f"Type='{'sugeno' if sug else 'mamdani'}'",
        "Version=2.0",
        f"NumInputs={len(s.inputs)}",
        f"NumOutputs={len(s.outputs)}",
        f"NumRules={len(s.rules)}",
        f"AndMethod='{s.and_method}'",
        f"OrMethod='{s.or_method}'",
        f"ImpMethod='{'prod' if sug else s.imp_method}'",
        f"AggMethod='{'sum' if sug else s.agg_method}'",
        f"DefuzzMethod='{s.defuzz_method}'",
    ]
    extras = dict(empty=s.empty, clip_inputs=s.clip_inputs)
    if not sug:
        extras.update(convention=s.convention, n_points=s.n_points)
    for k, attr in _EXTRA_KEYS.items():
        if attr in extras and extras[attr] != _MAMDANI_DEFAULTS[attr]:
            v = extras[attr]
            L.append(f"{k}={int(v) if isinstance(v, (bool, int)) else repr(v)}".replace('"', "'"))
    for sec, vs in (("Input", s.inputs), ("Output", s.outputs)):
        for i, v in enumerate(vs, 1):
            lo, hi = (float(r) for r in np.asarray(v.range))
            L += ["", f"[{sec}{i}]", f"Name='{v.name}'", f"Range=[{_num(lo)} {_num(hi)}]", f"NumMFs={len(v.terms)}"]
            for k, (t, mf) in enumerate(zip(v.term_names, v.terms), 1):
                L.append(f"MF{k}='{t}':'{mf.kind}',[{' '.join(_num(p) for p in np.asarray(mf.params))}]")
    L += ["", "[Rules]"]
    for r, w in zip(s.rules, np.asarray(s.weights)):
        L.append(
            f"{' '.join(str(a) for a in r.antecedent)}, {' '.join(str(c) for c in r.consequent)} "
            f"({_num(w)}) : {1 if r.connective == 'and' else 2}"
        )
    return "\n".join(L) + "\n"


_SECTION = re.compile(r"^\[(\w+)\]\s*$")
_MF = re.compile(r"^MF(\d+)\s*=\s*'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]\s*$")
_RULE = re.compile(r"^([-\d\s.]+),([-\d\s.]+)\(\s*([-+\d.eE]+)\s*\)\s*:\s*(\d)\s*$")


def from_fis(text: str, source: str | None = None):
    """Parse MATLAB ``.fis`` text (type-1 Mamdani or Sugeno)."""
    sections: list[tuple[str, list[tuple[int, str]]]] = []
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith(("%", "#")):
            continue
        m = _SECTION.match(line)
        if m:
            sections.append((m.group(1), []))
        elif not sections:
            raise ConfigError(f"line {n}: expected a [System] section first, got {line!r}", source=source)
        else:
            sections[-1][1].append((n, line))
    names = [s for s, _ in sections]
    if "System" not in names:
        raise ConfigError("missing [System] section", source=source)
    if "Rules" not in names:
        raise ConfigError("missing [Rules] section", source=source)

    def kv(lines, sec):
        d = {}
        for n, line in lines:
            if sec != "Rules" and _MF.match(line):
                d.setdefault("_mfs", []).append((n, line))
                continue
            if "=" not in line:
                raise ConfigError(f"line {n}: expected Key=Value in [{sec}], got {line!r}", source=source)
            k, v = line.split("=", 1)
            d[k.strip()] = v.strip()
        return d

    def sval(d, k, sec, default=None):
        if k not in d:
            if default is not None:
                return default
            raise ConfigError(f"[{sec}] is missing {k}", source=source, key=f"{sec}.{k}")
        return d[k].strip().strip("'\"")

    def whole(d, k, sec, default=None):
        """A whole number ``k`` of ``[sec]`` (NumInputs, NumMFs, NumRules, ...)."""
        v = sval(d, k, sec, default)
        try:
            n = float(v)
        except ValueError:
            n = math.nan
        if not (n >= 0 and n == int(n)):
            raise ConfigError(f"{k} must be a whole number >= 0, got {v!r}", source=source, key=f"{sec}.{k}")
        return int(n)

    def nums(s, where):
        try:
            return [float(t) for t in s.replace(",", " ").split()]
        except ValueError as exc:
            raise ConfigError(f"expected numbers, got {s!r}", source=source, key=where) from exc

    sysd = kv(dict(sections)["System"], "System")
    ftype = sval(sysd, "Type", "System").lower()
    if ftype not in ("mamdani", "sugeno"):
        raise UnknownNameError("FIS type (type-1 only)", ftype, ["mamdani", "sugeno"], source=source, key="System.Type")
    sug = ftype == "sugeno"

    def read_vars(prefix, count, sugeno_output=False, n_in=0):
        out = []
        for i in range(1, count + 1):
            sec = f"{prefix}{i}"
            if sec not in names:
                raise ConfigError(f"missing [{sec}] section (Num{prefix}s={count})", source=source)
            d = kv(dict(sections)[sec], sec)
            rng = nums(sval(d, "Range", sec).strip("[]"), f"{sec}.Range")
            terms = []
            for _n, line in d.get("_mfs", []):
                m = _MF.match(line)
                terms.append((m.group(2), m.group(3), nums(m.group(4), f"{sec}.MF{m.group(1)}")))
            nmf = whole(d, "NumMFs", sec, str(len(terms)))
            if nmf != len(terms):
                raise ConfigError(f"NumMFs={nmf} but {len(terms)} MF lines", source=source, key=f"{sec}.NumMFs")
            out.append(
                variable(
                    sval(d, "Name", sec),
                    rng,
                    terms,
                    source=source,
                    key=f"{sec} ({sval(d, 'Name', sec)})",
                    sugeno_output=sugeno_output,
                    n_inputs=n_in,
                )
            )
        return out

    n_in = whole(sysd, "NumInputs", "System")
    n_out = whole(sysd, "NumOutputs", "System")
    ins = read_vars("Input", n_in)
    outs = read_vars("Output", n_out, sug, n_in)
    rules = []
    for n, line in dict(sections)["Rules"]:
        m = _RULE.match(line)
        if not m:
            raise ConfigError(
                f"line {n}: rule must read 'a1 .. an, c1 .. cm (w) : 1|2', got {line!r}", source=source, key="Rules"
            )
        ante = [int(float(t)) for t in m.group(1).split()]
        cons = [int(float(t)) for t in m.group(2).split()]
        conn = {"1": "and", "2": "or"}.get(m.group(4))
        if conn is None:
            raise ConfigError(f"line {n}: rule connective must be 1 (AND) or 2 (OR), got {m.group(4)}", source=source)
        rules.append((ante, cons, float(m.group(3)), conn))
    if "NumRules" in sysd and whole(sysd, "NumRules", "System") != len(rules):
        raise ConfigError(
            f"NumRules={whole(sysd, 'NumRules', 'System')} but [Rules] holds {len(rules)} rule(s)",
            source=source,
            key="System.NumRules",
        )
    kw = dict(
        name=sval(sysd, "Name", "System", "fis"),
        and_method=sval(sysd, "AndMethod", "System", "prod" if sug else "min"),
        or_method=sval(sysd, "OrMethod", "System", "probor" if sug else "max"),
        defuzz_method=sval(sysd, "DefuzzMethod", "System", "wtaver" if sug else "centroid"),
    )
    if not sug:
        kw.update(
            imp_method=sval(sysd, "ImpMethod", "System", "min"), agg_method=sval(sysd, "AggMethod", "System", "max")
        )
    for k, attr in _EXTRA_KEYS.items():
        if k in sysd:
            v = sval(sysd, k, "System")
            kw[attr] = int(float(v)) if attr == "n_points" else bool(int(float(v))) if attr == "clip_inputs" else v
    if sug:
        kw.pop("convention", None)
        kw.pop("n_points", None)
    return (sugeno if sug else mamdani)(ins, outs, rules, source=source, **kw)


# ----------------------------------------------------------------------------- files


def load(path) -> MamdaniSystem | SugenoSystem:
    """Load a ``.fis`` or ``.toml`` file (by extension)."""
    from ..core.tomlio import read_text

    p = Path(path)
    if p.suffix.lower() not in (".fis", ".toml"):
        raise ConfigError("expected a .fis or .toml file", source=str(p))
    text = read_text(p, "fuzzy system file")
    if p.suffix.lower() == ".fis":
        return from_fis(text, source=str(p))
    return from_toml(text, source=str(p))


def save(s, path) -> Path:
    """Write a system to ``.fis`` or ``.toml`` (by extension)."""
    p = Path(path)
    if p.suffix.lower() == ".fis":
        p.write_text(to_fis(s), encoding="utf-8")
    elif p.suffix.lower() == ".toml":
        p.write_text(to_toml(s), encoding="utf-8")
    else:
        raise ConfigError("expected a .fis or .toml file name", source=str(p))
    return p


_BUILTIN_DIR = Path(__file__).parent / "systems"


def builtin_names() -> list[str]:
    """Names of the shipped example systems (``systems/*.fis|*.toml``)."""
    return sorted({p.stem for p in _BUILTIN_DIR.iterdir() if p.suffix in (".fis", ".toml")})


def load_builtin(name: str):
    """Load a shipped system by name, e.g. ``load_builtin("tipping")`` or ``"afflc_gamma"``."""
    for ext in (".toml", ".fis"):
        p = _BUILTIN_DIR / f"{name}{ext}"
        if p.is_file():
            return load(p)
    raise UnknownNameError("built-in fuzzy system", name, builtin_names())
