"""The study store: one ``.npz`` shard per case (write-then-rename), a consolidated index, provenance.

Layout of a store directory::

    study.json            provenance: study name, config hash, study seed, code version, created (UTC)
    cases/<key>.npz       one case: its arrays and scalars, plus ``meta`` (JSON: case parameters, seed,
                          config hash, code version, seconds); present = complete
    failed/<key>.json     a case that raised: its error and traceback (retried by the next run)
    index.json            consolidated table (one row per stored case: parameters and scalars), rebuilt
                          from the shards by :meth:`Store.consolidate` (so it can never disagree with them)

Why shards and not zarr/xarray or Parquet: no new dependency (neither zarr, xarray nor pyarrow is installed
here), a case is either wholly there or absent by POSIX ``rename`` atomicity (a shard is written to
``cases/.tmp-<key>-<pid>`` in full, fsynced, then renamed), the writer is the single client process (the
workers return results, they never write), so no case is written twice; the shards are plain numpy
(``np.load``) and the index plain JSON, open to any tool. Measured in ``skewwind bench study``: write
plus rename of one default-bridge case shard, and its size.

A store belongs to one study: :meth:`Store.open` refuses a store whose ``study.json`` carries another
config hash (:class:`StoreMismatchError`, a ValueError: exit 2 on the command line).
"""

from __future__ import annotations

from datetime import datetime, timezone
import hashlib
import io
import json
import os
from pathlib import Path

import numpy as np

import skewwind_ros

__all__ = ["Store", "StoreMismatchError", "StoreWriteError", "code_version"]


class StoreMismatchError(ValueError):
    """The store was made by another study (another config hash)."""


class StoreWriteError(ValueError):
    """A shard could not be written (disk full, read-only, quota): the run stops, nothing half-written."""


def code_version() -> str:
    """``<package version>+<sha256 of the physics sources>[:12]`` (what a stored number depends on)."""
    root = Path(skewwind_ros.__file__).parent
    h = hashlib.sha256()
    for sub in ("theory", "wind", "structure", "flutter", "studies"):
        for p in sorted((root / sub).glob("*.py")):
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return f"{skewwind_ros.__version__}+{h.hexdigest()[:12]}"


def _atomic_write(path: Path, data: bytes) -> None:
    """Write to a temporary name, fsync, rename (atomic); an OSError leaves no file and raises
    :class:`StoreWriteError` naming the path and the reason."""
    tmp = path.parent / f".tmp-{path.name}-{os.getpid()}"
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise StoreWriteError(f"{path}: cannot write the study store ({exc.strerror or exc}); the cases "
                              "stored so far are intact, free space and rerun to resume") from None


class Store:
    """A study store directory (module docstring). Use :meth:`open`."""

    def __init__(self, root: Path, meta: dict):
        self.root = Path(root)
        self.meta = meta
        self.cases_dir = self.root / "cases"
        self.failed_dir = self.root / "failed"

    @classmethod
    def open(cls, root: str | Path, spec=None, create: bool = True) -> Store:
        """Open (and with ``spec`` and ``create``, create) a store; refuse one of another study."""
        root = Path(root)
        meta_p = root / "study.json"
        if meta_p.exists():
            try:
                meta = json.loads(meta_p.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise ValueError(f"{meta_p}: not a study store ({exc})") from None
            if spec is not None and meta.get("config_hash") != spec.config_hash:
                raise StoreMismatchError(f"{root}: store of another study (config hash "
                                         f"{meta.get('config_hash')}, this study {spec.config_hash}); "
                                         "use another --store or delete it")
        elif spec is None or not create:
            raise FileNotFoundError(f"{root}: no study store here (run the study first)")
        else:
            if root.exists() and any(p for p in root.iterdir() if not p.name.startswith(".")):
                raise ValueError(f"{root}: exists and is not a study store (refusing to write into it)")
            root.mkdir(parents=True, exist_ok=True)
            meta = {"study": spec.settings.name, "config_hash": spec.config_hash, "seed": spec.settings.seed,
                    "code_version": code_version(), "source": spec.source,
                    "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                    "n_cases": len(spec.cases), "n_flutter": len(spec.flutter)}
            (root / "cases").mkdir(exist_ok=True)
            (root / "failed").mkdir(exist_ok=True)
            _atomic_write(meta_p, json.dumps(meta, indent=1).encode())
        st = cls(root, meta)
        st.cases_dir.mkdir(exist_ok=True)
        st.failed_dir.mkdir(exist_ok=True)
        for tmp in st.cases_dir.glob(".tmp-*"):  # a write interrupted before its rename: never a case
            tmp.unlink(missing_ok=True)
        return st

    # ------------------------------------------------------------------ contents
    def done_keys(self) -> set[str]:
        return {p.stem for p in self.cases_dir.glob("*.npz")}

    def failed_keys(self) -> set[str]:
        return {p.stem for p in self.failed_dir.glob("*.json")}

    def write(self, task, result: dict, seconds: float, seed: int | None = None) -> None:
        """Store one completed case (atomically); clears a failure record of the same key."""
        params = task.params() if hasattr(task, "params") else {
            "bridge": task.bridge, "approach": task.approach, "direction_deg": task.direction_deg}
        meta = {"key": task.key, "params": params, "seed": seed, "config_hash": self.meta["config_hash"],
                "code_version": code_version(), "seconds": round(float(seconds), 4)}
        buf = io.BytesIO()
        np.savez(buf, meta=np.array(json.dumps(meta, sort_keys=True)), **result)
        _atomic_write(self.cases_dir / f"{task.key}.npz", buf.getvalue())
        (self.failed_dir / f"{task.key}.json").unlink(missing_ok=True)

    def write_failure(self, task, error: str, tb: str = "") -> None:
        rec = {"key": task.key, "error": error, "traceback": tb}
        _atomic_write(self.failed_dir / f"{task.key}.json", json.dumps(rec, indent=1).encode())

    def read(self, key: str) -> tuple[dict, dict]:
        """(meta, arrays) of one stored case."""
        with np.load(self.cases_dir / f"{key}.npz") as z:
            arrays = {k: z[k] for k in z.files if k != "meta"}
            meta = json.loads(str(z["meta"]))
        return meta, arrays

    def failures(self) -> list[dict]:
        return [json.loads(p.read_text(encoding="utf-8")) for p in sorted(self.failed_dir.glob("*.json"))]

    def consolidate(self) -> list[dict]:
        """Rebuild ``index.json`` from the shards (atomically); returns its rows (params + scalars)."""
        rows = []
        for key in sorted(self.done_keys()):
            meta, arr = self.read(key)
            row = {"key": key, **meta["params"], "seed": meta["seed"]}
            row.update({k: float(v) for k, v in arr.items() if np.ndim(v) == 0})
            rows.append(row)
        _atomic_write(self.root / "index.json", json.dumps({"study": self.meta, "rows": rows}).encode())
        return rows
