"""A persistent store of compiled programs, keyed without tracing.

JAX's persistent compilation cache keys a program by its lowered module, so a warm run still
traces and lowers every closed loop before it can look the executable up, most of a warm run's
start. This store keys an executable by what its trace is
a function of instead, all known before tracing:

- the program's name, and the static structure of its arguments: every pytree node type and its
  static (meta) fields, described value by value (``_Description``), and every leaf's shape,
  dtype, weak type and device;
- the code, by content: every file of the fuzzyflight package (its modules and data files),
  every other module file loaded when the process makes its first key (plugins, user code, JAX,
  NumPy, ...; not the standard library, nor a few packages that never run inside a trace:
  plotting, tables, the terminal), and the modules that define the argument's types. Nothing
  enters by name, size or modification time, which a changed file can keep;
- JAX's configuration, the XLA and fuzzyflight environment variables, the Python and JAX
  versions, and the machine (CPU model and flags, device count).

An argument the key cannot describe (a lambda, an object of an unknown class in a static field)
makes the program uncacheable: :func:`key` returns ``None`` and the caller compiles as usual.

The store lives next to JAX's cache (``<jax_compilation_cache_dir>/fuzzyflight-executables``)
and exists only while that cache is on (the CLI turns it on; ``FUZZYFLIGHT_JAX_CACHE=0`` turns
both off). JAX's own cache is kept from writing the programs this store holds, so that a missing
entry compiles afresh; what is compiled is written as it is. An executable that JAX itself loaded
from its cache (a copy written outside this store; seen through JAX's monitoring events)
serialises without its kernels and fails when called, so such an executable is written only
after its bytes, read back, have run. An entry that cannot be read back, or whose executable
fails for missing kernels, is deleted and the program compiled again.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import functools
import hashlib
import os
import pickle
import sys
import sysconfig
import tempfile
import threading
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["key", "directory", "Program", "call"]

#: Bumped when the file layout or the key's recipe changes.
_FORMAT = b"fuzzyflight-executable-4\n"

#: Packages whose code never runs inside a trace: their versions would only split the key.
_NEVER_TRACED = frozenset(
    """
matplotlib mpl_toolkits PIL pandas pyarrow rich pygments markdown_it mdurl IPython ipykernel
jupyter_client jupyter_core zmq tornado traitlets _pytest pytest pluggy xdist execnet hypothesis
dask distributed tqdm kiwisolver fontTools contourpy cycler pyparsing dateutil pytz tzdata
pydantic pydantic_core optuna cma sqlalchemy alembic colorlog numba llvmlite skfuzzy filterpy
simpful networkx daqp osqp tomli_w yaml cloudpickle msgpack psutil toolz tblib zict sortedcontainers
fsspec partd locket jinja2 markupsafe click packaging certifi urllib3 idna charset_normalizer
requests six setuptools pkg_resources _distutils_hack pip wheel debugpy
""".split()
)


#: fuzzyflight's own source folder (its files enter the key by content).
_PACKAGE = str(Path(__file__).resolve().parent.parent) + os.sep


class _Uncacheable(Exception):
    pass


def directory() -> Path | None:
    """Where the store is (``None``: JAX's persistent cache, and with it the store, is off)."""
    import jax

    where = jax.config.values.get("jax_compilation_cache_dir")
    if not where or not jax.config.values.get("jax_enable_compilation_cache", True):
        return None
    return Path(where) / "fuzzyflight-executables"


# -- the key ---------------------------------------------------------------------------------
class _Description:
    """The text of a key's static part, and the modules whose code it names."""

    def __init__(self):
        self.parts: list[str] = []
        self.modules: set[str] = set()

    def name(self, obj: Any) -> str:
        """``module:qualname`` of a class or a module-level function (closures are refused: what
        they compute depends on the cells they captured)."""
        mod, qual = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if not mod or not qual or "<" in qual:
            raise _Uncacheable(f"{obj!r} has no importable name")
        self.modules.add(mod)
        return f"{mod}:{qual}"

    def value(self, obj: Any) -> None:
        """Describe a static value: equal descriptions, equal values (as far as a trace can
        tell). Raises ``_Uncacheable`` for what it cannot describe."""
        out = self.parts
        if obj is None or isinstance(obj, (bool, int, float, complex, str, bytes)):
            out.append(f"{type(obj).__name__}:{obj!r}")
        elif isinstance(obj, (tuple, list)):
            out.append(f"{type(obj).__name__}[{len(obj)}")
            for x in obj:
                self.value(x)
            out.append("]")
        elif isinstance(obj, dict):
            out.append(f"dict[{len(obj)}")
            for k, v in obj.items():
                self.value(k)
                self.value(v)
            out.append("]")
        elif isinstance(obj, (set, frozenset)):
            items = []
            for x in obj:
                one = _Description()
                one.value(x)
                self.modules |= one.modules
                items.append("\x1f".join(one.parts))
            out.append(f"{type(obj).__name__}[{len(obj)}:" + "\x1e".join(sorted(items)) + "]")
        elif isinstance(obj, np.ndarray):
            if obj.dtype.hasobject:
                self.value(obj.tolist())
            else:
                data = np.ascontiguousarray(obj)
                out.append(f"ndarray:{data.dtype.str}:{data.shape}:{hashlib.sha256(data.tobytes()).hexdigest()}")
        elif isinstance(obj, np.generic):
            out.append(f"np.{obj.dtype.str}:{obj.item()!r}")
        elif isinstance(obj, np.dtype):
            out.append(f"dtype:{obj.str}")
        elif isinstance(obj, enum.Enum):
            out.append(f"enum:{self.name(type(obj))}.{obj.name}")
        elif isinstance(obj, type):
            out.append(f"type:{self.name(obj)}")
        elif isinstance(obj, (types.FunctionType, types.BuiltinFunctionType)):
            out.append(f"function:{self.name(obj)}")
        elif isinstance(obj, functools.partial):
            out.append("partial[")
            self.value(obj.func)
            self.value(obj.args)
            self.value(obj.keywords)
            out.append("]")
        elif dataclasses.is_dataclass(obj):
            out.append(f"dataclass:{self.name(type(obj))}[")
            for f in dataclasses.fields(obj):
                out.append(f.name)
                self.value(getattr(obj, f.name))
            out.append("]")
        else:
            raise _Uncacheable(f"cannot describe a {type(obj).__qualname__}")

    def tree(self, treedef) -> None:
        """Describe a pytree structure: node types, their static data, the leaves' places."""
        node = treedef.node_data()
        if node is None:
            self.parts.append("leaf" if treedef.num_leaves == 1 else "none")
            return
        typ, aux = node
        self.parts.append(f"node:{self.name(typ)}(")
        self.value(aux)
        for child in treedef.children():
            self.tree(child)
        self.parts.append(")")


@functools.lru_cache(maxsize=1)
def _package_digest() -> str:
    """SHA-256 of every file of the fuzzyflight package (all of them: modules imported lazily
    inside a trace count too, and so do the data files a trace may read: FIS tables, presets)."""
    root = Path(_PACKAGE)
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts:
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def _stdlib_dirs() -> tuple[tuple[str, ...], tuple[str, ...]]:
    paths = sysconfig.get_paths()
    std = tuple(os.path.realpath(paths[k]) + os.sep for k in ("stdlib", "platstdlib") if k in paths)
    site = tuple(os.path.realpath(paths[k]) + os.sep for k in ("purelib", "platlib") if k in paths)
    return std, site


@functools.cache
def _file_digest(path: str) -> str:
    """``path:SHA-256`` of a module file's contents (read once per process)."""
    try:
        with open(path, "rb") as fh:
            return f"{path}:{hashlib.sha256(fh.read()).hexdigest()}"
    except OSError:
        return f"{path}:missing"


@functools.lru_cache(maxsize=1)
def _loaded_modules() -> str:
    """``path:SHA-256`` of every module file loaded when the first key is made, outside the
    standard library, fuzzyflight and :data:`_NEVER_TRACED` (taken once: modules imported later
    in the process would change the key of the same program; the modules that define the
    argument types are added to each key, :func:`_defining_files`)."""
    std, site = _stdlib_dirs()
    out = set()
    for name, mod in list(sys.modules.items()):
        f = getattr(mod, "__file__", None)
        if not f or name.partition(".")[0] in _NEVER_TRACED:
            continue
        real = os.path.realpath(f)
        if not (real.startswith(_PACKAGE) or (real.startswith(std) and not real.startswith(site))):
            out.add(_file_digest(real))
    return "\n".join(sorted(out))


def _defining_files(modules: set[str]) -> list[str]:
    """``path:SHA-256`` of the modules (outside fuzzyflight) that define the classes and
    functions named in an argument's structure."""
    out = set()
    for name in modules:
        mod = sys.modules.get(name)
        f = getattr(mod, "__file__", None)
        if f and not os.path.realpath(f).startswith(_PACKAGE):
            out.add(_file_digest(os.path.realpath(f)))
    return sorted(out)


@functools.lru_cache(maxsize=1)
def _machine() -> str:
    import platform

    cpu = ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith(("model name", "flags")):
                    cpu += line
                elif not line.strip() and cpu:
                    break
    except OSError:
        cpu = platform.processor()
    return f"{platform.machine()}|{sys.version}|{cpu}"


def _environment() -> list[str]:
    import jax

    cfg = sorted(
        (k, repr(v)) for k, v in jax.config.values.items() if v is None or isinstance(v, (bool, int, float, str))
    )
    env = sorted((k, v) for k, v in os.environ.items() if k.startswith(("XLA_", "JAX_", "FUZZYFLIGHT_", "TF_")))
    dev = jax.local_devices()
    return [repr(cfg), repr(env), f"{jax.__version__}|{len(dev)}|{dev[0].platform}|{dev[0].client.platform_version}"]


def key(name: str, args: tuple) -> str | None:
    """The store key of program ``name`` called with ``args`` (``None``: not storable).

    ``args`` are the call's actual arguments (placed on their devices): their leaves' abstract
    values and devices and their static structure enter the key, their values do not."""
    import jax

    leaves, treedef = jax.tree.flatten(args)
    parts = [name, _package_digest(), _machine(), *_environment(), _loaded_modules()]
    static = _Description()
    try:
        static.tree(treedef)
    except _Uncacheable:
        return None
    parts += [*static.parts, *_defining_files(static.modules)]
    for leaf in leaves:
        if isinstance(leaf, jax.Array):
            parts.append(f"{jax.typeof(leaf)!r}|{leaf.sharding}")
        elif isinstance(leaf, (np.ndarray, np.generic)):
            parts.append(f"host:{leaf.dtype.str}:{np.shape(leaf)}")
        elif isinstance(leaf, (bool, int, float, complex)):
            parts.append(f"py:{type(leaf).__name__}")
        else:
            return None
    return hashlib.sha256("\x00".join(parts).encode()).hexdigest()


# -- reading and writing ---------------------------------------------------------------------
def _missing_kernel(err: Exception) -> bool:
    """An executable serialised without its kernels (XLA: ``Function … not found``)."""
    return "not found" in str(err)


def _path(k: str) -> Path | None:
    d = directory()
    return None if d is None else d / f"{k}.bin"


def _uses_lapack(compiled) -> bool:
    """Whether an executable calls jaxlib's LAPACK kernels (``jnp.linalg``: Cholesky, solves,
    eigenvalues)."""
    return 'custom_call_target="lapack_' in compiled.as_text()


def _lapack_ready() -> bool:
    """Initialise jaxlib's LAPACK kernels. jaxlib binds them to SciPy's LAPACK when it lowers the
    first linear-algebra operation; a process that only loads a stored executable lowers none,
    and running one that calls them crashed (a segmentation fault: the attitude controllers' QP
    solves, on the second run of `fuzzyflight run attitude-disturbance`). ``False``: not possible
    with this jaxlib, so such an entry is compiled again (and its lowering initialises them)."""
    try:
        from jaxlib import lapack

        lapack.prepare_lapack_call("potrf_ffi", np.dtype(np.float64))
        return True
    except Exception:  # pragma: no cover - another jaxlib layout
        return False


def _run_loaded(payload: bytes, args: tuple, device):
    """``(executable, outputs)``: the executable of ``payload`` loaded and run on ``args``, or
    ``None`` when it cannot be (unreadable, serialised without its kernels, which fails only
    when its outputs are waited for, or calling LAPACK that cannot be initialised). Any other
    runtime error is raised."""
    import jax
    from jax.experimental import serialize_executable as se

    try:
        exe_bytes, out_tree, lapack = pickle.loads(payload)
        if lapack and not _lapack_ready():
            return None
        in_tree = jax.tree.structure((tuple(args), {}))
        exe = se.deserialize_and_load(exe_bytes, in_tree, out_tree, execution_devices=[device])
        return exe, jax.block_until_ready(exe(*args))
    except Exception as e:
        if isinstance(e, jax.errors.JaxRuntimeError) and not _missing_kernel(e):
            raise
        return None


def _write(path: Path, payload: bytes) -> None:
    """Write atomically: concurrent runs of the same program each write a whole file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(_FORMAT + payload)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


#: per thread: whether JAX's persistent cache supplied the executable last compiled here
_LOCAL = threading.local()


def _note_jax_cache_hit(event: str, **_kwargs) -> None:
    if event == "/jax/compilation_cache/cache_hits":
        _LOCAL.jax_cache_hit = True


@functools.lru_cache(maxsize=1)
def _listen_for_jax_cache_hits() -> None:
    import jax

    jax.monitoring.register_event_listener(_note_jax_cache_hit)


@contextlib.contextmanager
def _jax_cache_writes_off():
    """In this thread, keep JAX's persistent cache from writing what is compiled (so that it never
    holds a program of this store: such a copy, loaded, would not serialise)."""
    try:
        from jax._src import config as _cfg

        state = _cfg.persistent_cache_min_compile_time_secs
    except (ImportError, AttributeError):  # pragma: no cover - another JAX layout: JAX writes as usual
        yield
        return
    with state(float("inf")):
        yield


#: Executables read or stored by this process, ``(key, device id) → executable``: a program run
#: again (the metrics of each controller, a second run in a notebook) is not read back again.
_IN_MEMORY: dict[tuple[str | None, int], Any] = {}
_KEPT = 64
_KEEP_LOCK = threading.Lock()


@dataclasses.dataclass
class Program:
    """One call of a jitted function, ready to run: from the store when it holds the program,
    otherwise traced now (so that a bad input fails before anything compiles) and compiled by
    :meth:`run`.

    Parameters
    ----------
    name
        The program's name in the key (include what distinguishes the jitted function).
    fn
        The jitted function.
    args
        Its arguments, on ``device``.
    device
        The device it runs on.
    trace
        ``trace()`` → ``fn.trace(*args)`` with the caller's error handling.
    """

    name: str
    fn: Callable
    args: tuple
    device: Any
    trace: Callable[[], Any]
    key: str | None = None
    traced: Any = None
    #: where the executable came from: ``"memory"`` (this process had it), ``"store"``,
    #: ``"compiled"`` (and stored) or ``"jax"`` (compiled, not storable)
    source: str = ""

    def __post_init__(self):
        self.key = key(self.name, self.args) if directory() is not None else None
        path = None if self.key is None else _path(self.key)
        if (self.key, self.device.id) not in _IN_MEMORY and (path is None or not path.is_file()):
            self.traced = self.trace()

    def _keep(self, exe) -> None:
        """Keep a working executable for later calls in this process (at most :data:`_KEPT`)."""
        with _KEEP_LOCK:  # closed loops finish in several threads
            _IN_MEMORY[(self.key, self.device.id)] = exe
            while len(_IN_MEMORY) > _KEPT:
                _IN_MEMORY.pop(next(iter(_IN_MEMORY)))

    def run(self):
        """Run the program (in any thread: XLA releases the GIL while compiling and running)."""
        path = None if self.key is None else _path(self.key)
        kept = _IN_MEMORY.get((self.key, self.device.id)) if self.key is not None else None
        if self.traced is None and kept is not None:
            self.source = "memory"
            return kept(*self.args)
        if self.traced is None and path is not None:
            try:
                raw = path.read_bytes()
            except OSError:
                raw = b""
            done = _run_loaded(raw[len(_FORMAT) :], self.args, self.device) if raw.startswith(_FORMAT) else None
            if done is not None:
                self.source = "store"
                self._keep(done[0])
                return done[1]
            with contextlib.suppress(OSError):  # unreadable, or without its kernels: compile again
                path.unlink()
            self.traced = self.trace()
        if path is None:
            self.source = "jax"
            return self.traced.lower().compile()(*self.args)
        _listen_for_jax_cache_hits()
        with _jax_cache_writes_off():
            _LOCAL.jax_cache_hit = False
            compiled = self.traced.lower().compile()
            from_jax_cache = _LOCAL.jax_cache_hit
        from jax.experimental import serialize_executable as se

        try:
            exe_bytes, _, out_tree = se.serialize(compiled)
            payload = pickle.dumps((exe_bytes, out_tree, _uses_lapack(compiled)), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # not serialisable (e.g. constants passed as arguments)
            payload = b""
        # compiled here, its bytes hold its kernels; given by JAX's cache (a copy written outside
        # this store), it is stored only if its bytes, read back, run
        done = None
        if payload:
            done = _run_loaded(payload, self.args, self.device) if from_jax_cache else (compiled, compiled(*self.args))
        if done is None:
            self.source = "jax"
            return compiled(*self.args)
        with contextlib.suppress(OSError):
            _write(path, payload)
        self.source = "compiled"
        self._keep(done[0])
        return done[1]


def call(name: str, fn: Any, *args, device=None):
    """``fn(*args)`` for a jitted ``fn``, through the store: the executable read back (or kept
    in memory), otherwise traced, compiled and stored. ``args`` are put on ``device``
    (default: the first local device); ``name`` names ``fn`` in the key."""
    import jax

    device = jax.local_devices()[0] if device is None else device
    placed = jax.device_put(args, device)
    return Program(name, fn, placed, device, lambda: fn.trace(*placed)).run()
