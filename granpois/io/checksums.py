"""Checksummed HDF5 datasets: written with the fletcher32 filter, read into errors that name them.

Every dataset of run.h5 (schema version >= 2) and checkpoint.h5 (>= 5) carries HDF5's fletcher32
checksum per chunk; HDF5 refuses to return a chunk whose checksum does not match ("filter returned
failure during read"). `read` turns that into `DamagedData` naming the file and the dataset, so a
flipped bit on disk is an error, never a silently wrong number. Older files have no checksums and
read as before.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import RunDirError

FILTERS = {"fletcher32": True}  # keyword arguments of h5py's create_dataset for every dataset


class DamagedData(RunDirError):
    """A dataset that fails its checksum (or cannot be read at all): `file`, `dataset`, `what`."""

    def __init__(self, file: Path, dataset: str, what: str):
        self.file, self.dataset, self.what = Path(file), dataset.lstrip("/"), what
        super().__init__(f"{self.file}: {self.what} in {self.dataset}")


def describe(exc: OSError) -> str:
    """'checksum mismatch' for HDF5's filter failure, else what HDF5 said."""
    text = str(exc)
    return "checksum mismatch" if "filter returned failure" in text or "checksum" in text else f"read error ({text})"


def read(dataset, selection=()):
    """dataset[selection]; DamagedData naming the file and dataset if HDF5 cannot return it."""
    try:
        return dataset[selection]
    except OSError as exc:
        raise DamagedData(dataset.file.filename, dataset.name, describe(exc)) from None


def damaged_rows(dataset, i0: int, i1: int) -> list[int]:
    """Indices i0 <= i < i1 along the first axis whose chunks fail to read (one chunk read at a time)."""
    step = dataset.chunks[0] if dataset.chunks else max(1, i1 - i0)
    bad = []
    for start in range((i0 // step) * step, i1, step):
        lo, hi = max(start, i0), min(start + step, i1)
        try:
            dataset[lo:hi]
        except OSError:
            bad.extend(range(lo, hi))
    return bad
