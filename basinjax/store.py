"""Persistent, resumable runs: finished trials written to disk as they complete.

A store is a directory: `manifest.json` (what run it belongs to: model, parameters,
ranges, n, seed and the settings that change results) and one netCDF file per batch
of finished trials, `part-000000.nc`, ... Each part is written to a temporary name
and renamed into place, so after a crash (Ctrl-C, SIGKILL, power loss) a part is
either whole or absent. Re-running the same call reads the parts back and integrates
only the trials they lack; the result equals that of an uninterrupted run, since a
trial's initial condition depends only on (seed, index) and its integration only on
its initial condition.

A store made by a different run (any difference in the manifest) or one whose parts
cannot be read is refused with a `StoreMismatch` error; nothing in it is changed.
"""

import json
import os
import threading
from pathlib import Path

import numpy as np
import xarray as xr

MANIFEST = "manifest.json"
FORMAT = "basinjax-store-1"
# Settings that change only speed, never results: a run may resume with others.
NEUTRAL_SETTINGS = ("setting_lanes", "setting_chunk_size", "setting_workers")


class StoreMismatch(ValueError):
    """The store belongs to another run, or is damaged."""


class _Part:
    """A batch of finished trials read back from disk (the shape of `Finished`)."""

    def __init__(self, ds: xr.Dataset):
        self.idx = ds["idx"].values
        self.status = ds["status"].values
        self.blocks = ds["blocks"].values
        self.features = ds["features"].values
        self.disc = ds["disc"].values
        self.final = ds["final"].values
        self.count = len(self.idx)


class Store:
    """An open store; see the module docstring."""

    def __init__(self, path, fingerprint: dict, n: int):
        self.path = Path(path)
        self.n = n
        self.fingerprint = {k: v for k, v in fingerprint.items() if k not in NEUTRAL_SETTINGS}
        self._lock = threading.Lock()
        self._open()

    def _open(self):
        manifest = self.path / MANIFEST
        if self.path.exists() and not manifest.exists():
            if any(self.path.iterdir()):
                raise StoreMismatch(
                    f"`store` {str(self.path)!r} exists but is not a basinjax store "
                    f"(no {MANIFEST}); choose a new path."
                )
        if not manifest.exists():
            self.path.mkdir(parents=True, exist_ok=True)
            text = json.dumps({"format": FORMAT, **self.fingerprint}, indent=1, sort_keys=True)
            _atomic_write_text(manifest, text)
            self._next = 0
            return
        try:
            saved = json.loads(manifest.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise StoreMismatch(
                f"`store` {str(self.path)!r}: unreadable {MANIFEST} ({e})."
            ) from None
        want = json.loads(json.dumps({"format": FORMAT, **self.fingerprint}, sort_keys=True))
        if saved != want:
            diff = sorted(k for k in set(saved) | set(want) if saved.get(k) != want.get(k))
            detail = "; ".join(
                f"{k}: store has {saved.get(k)!r}, this call {want.get(k)!r}" for k in diff[:6]
            )
            raise StoreMismatch(
                f"`store` {str(self.path)!r} belongs to a different run ({detail}). "
                "Use a new path, or repeat the original call to resume it."
            )
        self._next = len(self._part_files())

    def _part_files(self) -> list[Path]:
        return sorted(self.path.glob("part-*.nc"))

    def parts(self):
        """The stored batches, in the order they were written; checks each one."""
        seen = np.zeros(self.n, bool)
        for f in self._part_files():
            try:
                with xr.open_dataset(f) as ds:
                    part = _Part(ds.load())
            except Exception as e:  # any unreadable file is damage: refuse the store
                raise StoreMismatch(
                    f"`store` part {str(f)!r} is damaged and cannot be read ({e})."
                ) from None
            idx = part.idx
            if idx.size and (
                idx.min() < 0
                or idx.max() >= self.n
                or seen[idx].any()
                or len(np.unique(idx)) != idx.size
            ):
                raise StoreMismatch(
                    f"`store` part {str(f)!r} holds trial indices that do not fit this run."
                )
            seen[idx] = True
            yield part

    def write(self, out) -> None:
        """Write the finished trials of one batch (a `Finished` on the host)."""
        c = int(out.count)
        if c == 0:
            return
        ds = xr.Dataset(
            {
                "idx": ("slot", np.asarray(out.idx)[:c]),
                "status": ("slot", np.asarray(out.status)[:c]),
                "blocks": ("slot", np.asarray(out.blocks)[:c]),
                "features": (("slot", "feature"), np.asarray(out.features)[:c]),
                "disc": (("slot", "disc"), np.asarray(out.disc)[:c]),
                "final": (("slot", "state"), np.asarray(out.final)[:c]),
            }
        )
        with self._lock:
            name = self.path / f"part-{self._next:06d}.nc"
            self._next += 1
        tmp = name.with_suffix(".tmp")
        ds.to_netcdf(tmp)
        os.replace(tmp, name)


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
