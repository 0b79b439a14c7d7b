"""Comparing two HDF5 files dataset by dataset (values, dtypes and chunk shapes), for the tests."""

import h5py
import numpy as np


def datasets(path) -> dict:
    """name -> (value, dtype, chunks) of every dataset in the file."""
    out = {}
    with h5py.File(path, "r", locking=False) as f:
        f.visititems(lambda name, obj: out.__setitem__(name, (obj[()], obj.dtype, obj.chunks))
                     if isinstance(obj, h5py.Dataset) else None)
    return out


def assert_same_datasets(a, b) -> None:
    da, db = datasets(a), datasets(b)
    assert da.keys() == db.keys()
    for name, (value, dtype, chunks) in da.items():
        assert (dtype, chunks) == db[name][1:], name
        np.testing.assert_array_equal(value, db[name][0], err_msg=name)
