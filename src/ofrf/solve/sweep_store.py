"""A sweep's chunks on disk, so that an interrupted sweep resumes where it stopped.

Layout (a Zarr v2 hierarchy, written through xarray)::

    STORE/.zgroup, .zattrs     the root group; attrs: format, the sweep's fingerprint, the chunk count
    STORE/chunk-000012/        one group per finished chunk: its flat arrays (dimension ``point``)

A chunk is written to a temporary group beside it and renamed into place,
so a chunk group that exists is complete: a sweep killed while writing
leaves at most a ``.tmp-*`` folder, which the next open removes. The
fingerprint is the SHA-256 of everything the chunks depend on (model,
excitation, grid, method, chunking, versions); a store is only resumed
from by the same sweep. Writing is done by the calling process only, one
chunk at a time, so workers of a cluster never write the store.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OfrfError

__all__ = ["SweepStore", "STORE_FORMAT"]

#: the ``format`` attribute of a store's root group
STORE_FORMAT = "ofrf.sweep-store/1"
_LOCK = ".lock"


def _zarr() -> Any:
    try:
        import zarr
    except ImportError:
        raise OfrfError("--store needs zarr: pip install 'ofrf[distributed]'") from None
    return zarr


class SweepStore:
    """The chunk store of one sweep (open it with :meth:`open`)."""

    def __init__(self, path: Path, fingerprint: str) -> None:
        self.path, self.fingerprint = path, fingerprint

    @classmethod
    @contextlib.contextmanager
    def open(cls, path: str | Path, fingerprint: str) -> Iterator[SweepStore]:
        """Open (or create) the store at ``path`` for the sweep ``fingerprint``, locked for the block.

        Parameters
        ----------
        path
            The store's folder (created when missing; an empty folder is made a store).
        fingerprint
            The sweep's fingerprint (hex SHA-256): a store holding another one is refused.

        Raises
        ------
        OfrfError
            The folder holds something else (another sweep, other files), is used by another sweep
            right now, or cannot be written.
        """
        zarr = _zarr()
        p = Path(path)
        if p.exists() and not p.is_dir():
            raise OfrfError(f"--store {p}: exists and is not a folder")
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OfrfError(f"--store {p}: cannot create the folder ({exc.strerror})") from None
        with _locked(p):
            attrs = cls._root_attrs(zarr, p)
            if attrs is None:
                root = zarr.open_group(str(p), mode="w", zarr_format=2)
                root.attrs.update({"format": STORE_FORMAT, "fingerprint": fingerprint})
            elif attrs.get("fingerprint") != fingerprint:
                raise OfrfError(f"--store {p}: holds the chunks of another sweep (a different model, grid, "
                                "method or version); remove it or choose another folder")
            for tmp in p.glob(".tmp-*"):
                shutil.rmtree(tmp, ignore_errors=True)
            yield cls(p, fingerprint)

    @staticmethod
    def _root_attrs(zarr: Any, p: Path) -> dict[str, Any] | None:
        """The root group's attributes; ``None`` for an empty folder."""
        entries = [e for e in p.iterdir() if e.name != _LOCK]
        if not entries:
            return None
        if not (p / ".zgroup").is_file():
            raise OfrfError(f"--store {p}: is not empty and not a sweep store; choose an empty or new folder")
        attrs = dict(zarr.open_group(str(p), mode="r", zarr_format=2).attrs)
        if attrs.get("format") != STORE_FORMAT:
            raise OfrfError(f"--store {p}: is a Zarr group but not a sweep store (format {attrs.get('format')!r})")
        return attrs

    def _group(self, i: int) -> Path:
        return self.path / f"chunk-{i:06d}"

    def done(self, n: int) -> list[int]:
        """Indices below ``n`` of the chunks written.

        Parameters
        ----------
        n
            The sweep's chunk count.
        """
        return [i for i in range(n) if (self._group(i) / ".zgroup").is_file()]

    def write(self, i: int, data: dict[str, Any]) -> None:
        """Write chunk ``i`` atomically (a temporary group renamed into place).

        Parameters
        ----------
        i
            Chunk index.
        data
            Its arrays, as :func:`~ofrf.solve.sweep.chunk_arrays` gives them.
        """
        ds = _to_dataset(data)
        tmp = self.path / f".tmp-chunk-{i:06d}-{uuid.uuid4().hex[:8]}"
        try:
            ds.to_zarr(str(tmp), mode="w", zarr_format=2, consolidated=True)
            if self._group(i).exists():  # (written already: the same chunk, computed twice)
                shutil.rmtree(tmp)
            else:
                os.replace(tmp, self._group(i))
        except OSError as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            raise OfrfError(f"--store {self.path}: cannot write chunk {i} ({exc.strerror or exc})") from None

    def read(self, i: int) -> dict[str, Any]:
        """Chunk ``i``'s arrays, as :func:`~ofrf.solve.sweep.chunk_arrays` gave them.

        Parameters
        ----------
        i
            Chunk index (one of :meth:`done`).
        """
        import xarray as xr

        with xr.open_zarr(str(self._group(i)), consolidated=True, zarr_format=2) as ds:
            ds = ds.load()
        has_mu = bool(ds.attrs["stability"])
        return {
            "outputs": list(json.loads(ds.attrs["outputs"])),
            "output_harmonics": ds["output_harmonics"].values, "dof_harmonics": ds["dof_harmonics"].values,
            "status": _text(ds["status"].values), "message": _text(ds["message"].values),
            "harmonics_used": ds["harmonics_used"].values, "residual": ds["residual"].values,
            "iterations": ds["iterations"].values,
            "max_floquet_multiplier": ds["max_floquet_multiplier"].values if has_mu else None,
        }


def _text(values: np.ndarray) -> np.ndarray:
    """Strings read back from Zarr (object or variable-width dtype) as a fixed-width ``str`` array."""
    return np.array([str(v) for v in values.reshape(-1)], dtype=str).reshape(values.shape)


def _to_dataset(data: dict[str, Any]) -> Any:
    import xarray as xr

    v: dict[str, Any] = {
        "output_harmonics": (("point", "output", "harmonic"), data["output_harmonics"]),
        "dof_harmonics": (("point", "dof", "harmonic"), data["dof_harmonics"]),
        "status": (("point",), np.asarray(data["status"], dtype=object)),
        "message": (("point",), np.asarray(data["message"], dtype=object)),
    }
    for key in ("harmonics_used", "residual", "iterations"):
        v[key] = (("point",), data[key])
    mu = data["max_floquet_multiplier"]
    if mu is not None:
        v["max_floquet_multiplier"] = (("point",), mu)
    return xr.Dataset(v, attrs={"outputs": json.dumps(list(data["outputs"])), "stability": int(mu is not None)})


@contextlib.contextmanager
def _locked(p: Path) -> Iterator[None]:
    """An exclusive lock file in ``p`` for the block (a stale one, of a process that is gone, is taken over)."""
    lock = p / _LOCK
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or "0")
            except (OSError, ValueError):
                pid = 0
            if pid > 0 and _alive(pid):
                raise OfrfError(f"--store {p}: in use by another sweep (process {pid})") from None
            lock.unlink(missing_ok=True)
            continue
        except OSError as exc:
            raise OfrfError(f"--store {p}: cannot write ({exc.strerror})") from None
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        break
    else:  # pragma: no cover - a race with another process taking over the same stale lock
        raise OfrfError(f"--store {p}: in use by another sweep")
    try:
        yield
    finally:
        lock.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
