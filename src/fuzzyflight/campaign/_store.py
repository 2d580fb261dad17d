"""The results store: a folder with a Parquet dataset of one row per run.

Layout::

    OUT/
      campaign.json            kind, name, digest, run count, what the runs are (a campaign: spec and
                               scenarios resolved), versions
      runs/part-<first run>-<n runs>.parquet   one file per finished chunk
      report/                  written by ``fuzzyflight campaign report``

A chunk file is written to a hidden temporary name in ``runs/`` and renamed into place
(``os.replace`` is atomic on POSIX), so a crash never leaves a half-written part: every part
present is complete. A restarted campaign reads the run indices of the parts present and
simulates only the missing runs. Parts whose every row has status ``error`` (the chunk raised
an exception) are removed and rerun on restart.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import uuid
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.errors import ConfigError

__all__ = ["Store", "load_results", "STATUS_ERROR"]

STATUS_ERROR = "error"
_TMP = ".tmp-"
_UNITS = b"fuzzyflight.units"


class Store:
    """A campaign results folder (see the module docstring)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.runs_dir = self.root / "runs"

    # -- metadata ------------------------------------------------------------------------
    @property
    def meta_file(self) -> Path:
        return self.root / "campaign.json"

    def meta(self) -> dict:
        if not self.meta_file.is_file():
            raise ConfigError("not a campaign results folder (no campaign.json)", source=str(self.root))
        return json.loads(self.meta_file.read_text())

    @classmethod
    def open(cls, root: str | Path, what) -> "Store":
        """Create the folder for ``what``, or reopen it if it holds the same runs.

        ``what`` is a :class:`~fuzzyflight.campaign.Campaign`, or any description of a set of
        indexed runs with ``digest()`` (what determines the results) and ``manifest()`` (the
        JSON metadata written to ``campaign.json``, with ``kind`` and ``name``), such as the
        quadrotor benchmark's cells.

        Raises
        ------
        ConfigError
            If the folder holds other runs (another digest: spec, seed or scenario), is neither
            empty nor a results folder (files of someone else's), or cannot be created.
        """
        store = cls(root)
        manifest = what.manifest()
        kind = manifest["kind"]
        if store.root.exists() and not store.root.is_dir():
            raise ConfigError(f"exists and is not a folder; give a folder for the {kind} results", source=str(root))
        if store.root.is_dir() and not store.meta_file.is_file() and store._foreign():
            raise ConfigError(
                f"is a non-empty folder that is not a {kind} results folder (no campaign.json); "
                "refusing to write into it, give an empty or new folder as --out",
                source=str(root),
            )
        try:
            store.runs_dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ConfigError(f"cannot create the {kind} results folder: {e.strerror or e}", source=str(root)) from None
        for f in store.runs_dir.glob(_TMP + "*"):  # leftovers of an interrupted write
            f.unlink()
        digest = what.digest()
        if store.meta_file.is_file():
            old = store.meta()
            if old.get("digest") != digest:
                raise ConfigError(
                    f"this folder holds another {old.get('kind', 'campaign')} ({old.get('name')!r}, digest "
                    f"{str(old.get('digest'))[:12]}, not {digest[:12]}); use another folder",
                    source=str(store.root),
                )
            return store
        from ..core.provenance import git_state, versions

        meta = dict(
            **manifest,
            created=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            versions=versions(),
            git=git_state(),
        )
        _atomic_text(store.meta_file, json.dumps(meta, indent=1, default=float))
        return store

    def _foreign(self) -> list[Path]:
        """What the folder holds besides what an interrupted first start of a campaign leaves
        (an empty ``runs/``, a temporary file)."""
        return [
            p
            for p in self.root.iterdir()
            if not p.name.startswith(_TMP) and not (p == self.runs_dir and p.is_dir() and not any(p.iterdir()))
        ]

    # -- parts -----------------------------------------------------------------------------
    def parts(self) -> list[Path]:
        return sorted(p for p in self.runs_dir.glob("part-*.parquet"))

    def done_runs(self) -> np.ndarray:
        """Run indices already stored (parts of all-``error`` rows are removed: they will be rerun)."""
        import pyarrow.parquet as pq

        done = []
        for p in self.parts():
            t = pq.read_table(p, columns=["run", "status"])
            status = t.column("status").to_pylist()
            if status and all(s == STATUS_ERROR for s in status):
                p.unlink()
                continue
            done.append(np.asarray(t.column("run")))
        return np.concatenate(done) if done else np.zeros(0, dtype=np.int64)

    def write(self, df: pd.DataFrame) -> Path:
        """Write one chunk's rows atomically (temporary file, then rename)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        first, n = int(df["run"].min()), len(df)
        final = self.runs_dir / f"part-{first:09d}-{n:06d}.parquet"
        tmp = self.runs_dir / f"{_TMP}{uuid.uuid4().hex}.parquet"
        table = pa.Table.from_pandas(df, preserve_index=False)
        units = json.dumps(df.attrs.get("units", {})).encode()
        pq.write_table(table.replace_schema_metadata({**(table.schema.metadata or {}), _UNITS: units}), tmp)
        os.replace(tmp, final)
        return final

    def units(self) -> dict[str, str]:
        """Units of the metrics, ``{metric: unit}`` (from the parts' schema metadata)."""
        import pyarrow.parquet as pq

        out: dict[str, str] = {}
        for p in self.parts():
            out.update(json.loads(pq.read_schema(p).metadata.get(_UNITS, b"{}")))
        return out

    def load(self) -> pd.DataFrame:
        """Every stored run, one row per run, sorted by run index."""
        parts = [pd.read_parquet(p) for p in self.parts()]
        if not parts:
            return pd.DataFrame(columns=["run"])
        return pd.concat(parts, ignore_index=True).sort_values("run", kind="stable").reset_index(drop=True)


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f"{_TMP}{uuid.uuid4().hex}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def load_results(root: str | Path) -> pd.DataFrame:
    """The runs of a campaign results folder as a DataFrame (one row per run)."""
    store = Store(root)
    store.meta()
    return store.load()
