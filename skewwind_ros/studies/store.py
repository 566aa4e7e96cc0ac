"""The study store: ``.npz`` shards of complete cases (write-then-rename), a consolidated index, provenance.

Layout of a store directory::

    study.json            provenance: study name, config hash, study seed, code version, created (UTC)
    cases/s-<hash>.npz    a shard: one or more complete cases (a batch of the engine); member ``manifest``
                          (JSON list, one entry per case: key, parameters, seed, config hash, code version,
                          seconds) and the case arrays as ``<i>/<name>`` (i = position in the manifest);
                          present = every case in it complete
    failed/<key>.json     a case that raised: its error and traceback (retried by the next run)
    index.json            consolidated table (one row per stored case: parameters and scalars), rebuilt
                          from the shards by :meth:`Store.consolidate` (so it can never disagree with them)

Why shards and not zarr/xarray or Parquet: no new dependency (neither zarr, xarray nor pyarrow is installed
here), a shard is either wholly there or absent by POSIX ``rename`` atomicity (written to
``cases/.tmp-<name>-<pid>`` in full, fsynced, renamed, the directory fsynced), the writer is the single client
process (the workers return results, they never write), and :meth:`Store.write_many` drops a key already
stored, so no case is written twice; the shards are plain numpy (``np.load``) and the index plain JSON, open
to any tool. Several cases per shard: one fsync per batch instead of one per case (the fsync was 15-19 ms
here under load, 10-20 % of a 20-mode case). Measured in ``skewwind bench study``: write plus rename of one
shard, and its size. A shard of the first layout (one case, member ``meta``, named by its key) is read too.

A store belongs to one study: :meth:`Store.open` refuses a store whose ``study.json`` carries another
config hash (:class:`StoreMismatchError`, a ValueError: exit 2 on the command line).
"""

from __future__ import annotations

from datetime import datetime, timezone
from functools import lru_cache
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


@lru_cache(maxsize=1)
def code_version() -> str:
    """``<package version>+<sha256 of the physics sources>[:12]`` (what a stored number depends on)."""
    root = Path(skewwind_ros.__file__).parent
    h = hashlib.sha256()
    for sub in ("theory", "wind", "structure", "flutter", "studies"):
        for p in sorted((root / sub).glob("*.py")):
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return f"{skewwind_ros.__version__}+{h.hexdigest()[:12]}"


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (POSIX: fsync the directory); a no-op where unsupported."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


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
        _fsync_dir(path.parent)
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
        self._where: dict[str, tuple[Path, int | None]] = {}  # key -> (shard, position; None: old layout)
        self._seen: set[Path] = set()
        self._rows: dict[Path, dict] = {}  # shard -> {position: index row}, of the shards written or read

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
        st._scan()
        return st

    def _scan(self) -> None:
        """Map every stored key to its shard, reading the manifests of shards not seen yet (np.load reads
        one member of the zip); another Store object or process may have added shards since."""
        shards = sorted(self.cases_dir.glob("*.npz"))
        if len(shards) != len(self._seen) or set(shards) != self._seen:
            gone = self._seen - set(shards)
            if gone:
                self._where = {k: v for k, v in self._where.items() if v[0] not in gone}
            for p in shards:
                if p not in self._seen:
                    self._add_shard(p)
            self._seen = set(shards)

    def _add_shard(self, p: Path) -> None:
        try:
            with np.load(p) as z:
                keys = [m["key"] for m in json.loads(str(z["manifest"]))] if "manifest" in z.files else [None]
        except (OSError, ValueError, KeyError) as exc:
            raise ValueError(f"{p}: unreadable store shard ({exc}); move it away and rerun (its cases "
                             "are then recomputed)") from None
        for i, k in enumerate(keys):
            self._where.setdefault(p.stem if k is None else k, (p, None if k is None else i))

    # ------------------------------------------------------------------ contents
    def done_keys(self) -> set[str]:
        self._scan()
        return set(self._where)

    def failed_keys(self) -> set[str]:
        return {p.stem for p in self.failed_dir.glob("*.json")}

    def write(self, task, result: dict, seconds: float, seed: int | None = None) -> None:
        """Store one completed case (atomically); clears a failure record of the same key."""
        self.write_many([(task, result, seconds, seed)])

    def write_many(self, items) -> int:
        """Store completed cases ``[(task, result dict, seconds, seed), ...]`` as one shard (atomically: all
        or none); a key already stored is dropped (never written twice). Returns the cases written."""
        self._scan()
        items = [it for it in items if it[0].key not in self._where]
        keys = [it[0].key for it in items]
        if len(set(keys)) != len(keys):
            raise ValueError("write_many: a case key twice in one batch")
        if not items:
            return 0
        manifest, arrays = [], {}
        for i, (task, result, seconds, seed) in enumerate(items):
            params = task.params() if hasattr(task, "params") else {
                "bridge": task.bridge, "approach": task.approach, "direction_deg": task.direction_deg}
            manifest.append({"key": task.key, "params": params, "seed": seed,
                             "config_hash": self.meta["config_hash"], "code_version": code_version(),
                             "seconds": round(float(seconds), 4)})
            arrays.update({f"{i}/{k}": v for k, v in result.items()})
        name = "s-" + hashlib.sha256(" ".join(sorted(keys)).encode()).hexdigest()[:16]
        buf = io.BytesIO()
        text = json.dumps(manifest, sort_keys=True)
        np.savez(buf, manifest=np.array(text), **arrays)
        path = self.cases_dir / f"{name}.npz"
        _atomic_write(path, buf.getvalue())
        for i, k in enumerate(keys):
            self._where[k] = (path, i)
        self._seen.add(path)
        # the index rows of these cases as consolidate would read them back (the manifest as stored)
        self._rows[path] = {i: _row(m, it[1]) for i, (m, it) in enumerate(zip(json.loads(text), items))}
        for k in keys:
            (self.failed_dir / f"{k}.json").unlink(missing_ok=True)
        return len(items)

    def write_failure(self, task, error: str, tb: str = "") -> None:
        rec = {"key": task.key, "error": error, "traceback": tb}
        _atomic_write(self.failed_dir / f"{task.key}.json", json.dumps(rec, indent=1).encode())

    def read(self, key: str) -> tuple[dict, dict]:
        """(meta, arrays) of one stored case."""
        if key not in self._where:
            self._scan()
        path, i = self._where[key]
        with np.load(path) as z:
            return _case(z, i)

    def iter_cases(self):
        """(meta, arrays) of every stored case, shard by shard (each shard opened once)."""
        self._scan()
        by_shard: dict[Path, list] = {}
        for p, i in self._where.values():
            by_shard.setdefault(p, []).append(i)
        for p, pos in sorted(by_shard.items()):
            with np.load(p) as z:
                for i in pos:
                    yield _case(z, i)

    def failures(self) -> list[dict]:
        return [json.loads(p.read_text(encoding="utf-8")) for p in sorted(self.failed_dir.glob("*.json"))]

    def consolidate(self) -> list[dict]:
        """Rebuild ``index.json`` from the shards (atomically); returns its rows (params + scalars).

        The rows of the shards this object wrote or read before are kept (built from the same manifest and
        arrays as it wrote them); only the other shards are read (reading all of them was 1.9 CPU ms per
        case, more than writing them)."""
        self._scan()
        by_shard: dict[Path, list] = {}
        for p, i in self._where.values():
            by_shard.setdefault(p, []).append(i)
        rows = []
        for p, pos in sorted(by_shard.items()):
            known = self._rows.setdefault(p, {})
            if any(i not in known for i in pos):
                with np.load(p) as z:
                    for i in pos:
                        known[i] = _row(*_case(z, i))
            rows.extend(known[i] for i in pos)
        rows = sorted((dict(r) for r in rows), key=lambda r: r["key"])  # (copies: the kept rows stay intact)
        _atomic_write(self.root / "index.json", json.dumps({"study": self.meta, "rows": rows}).encode())
        return rows


def _row(meta: dict, arr: dict) -> dict:
    """The index row of a case: key, parameters, seed and its scalars (as floats)."""
    row = {"key": meta["key"], **meta["params"], "seed": meta["seed"]}
    row.update({k: float(v) for k, v in arr.items() if np.ndim(v) == 0})
    return row


def _case(z, i: int | None) -> tuple[dict, dict]:
    """(meta, arrays) of case ``i`` of an open shard (``None``: a one-case shard of the first layout)."""
    if i is None:
        return json.loads(str(z["meta"])), {k: z[k] for k in z.files if k != "meta"}
    meta = json.loads(str(z["manifest"]))[i]
    pre = f"{i}/"
    return meta, {k[len(pre):]: z[k] for k in z.files if k.startswith(pre)}
