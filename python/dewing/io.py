"""Result files, written atomically: a reader never sees a half-written file, and an interrupted
run leaves the previous file in place."""

import json
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["atomic_write_json", "atomic_savefig", "atomic_write_npz", "atomic_write_h5",
           "read_h5"]


def _atomic(path, write):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def atomic_write_json(path, data):
    """Write ``data`` (dicts, lists, numbers, numpy arrays) as JSON to ``path``."""
    def write(tmp):
        with open(tmp, "w") as f:
            json.dump(_jsonable(data), f, indent=2)
    return _atomic(path, write)


def atomic_write_npz(path, **arrays):
    """Write numpy arrays to a compressed ``.npz`` at ``path``."""
    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
    return _atomic(path, write)


def atomic_savefig(fig, path, **kwargs):
    """Save a matplotlib figure to ``path`` (format from its suffix)."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    return _atomic(path, lambda tmp: fig.savefig(tmp, format=fmt, **kwargs))


def atomic_write_h5(path, arrays: dict, attrs: dict = None):
    """Write numpy arrays as datasets and ``attrs`` (numbers, strings, or JSON-able dicts and
    lists, stored as JSON text) as file attributes of an HDF5 file (h5py), atomically."""
    import h5py

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            for k, v in arrays.items():
                f.create_dataset(k, data=np.asarray(v))
            for k, v in (attrs or {}).items():
                f.attrs[k] = json.dumps(_jsonable(v)) if isinstance(v, (dict, list, tuple)) else v
    return _atomic(path, write)


def read_h5(path):
    """The datasets (dict of arrays) and attributes (dict) of an HDF5 file of
    :func:`atomic_write_h5`; attributes stored as JSON come back decoded. ValueError naming the
    file if it cannot be read."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            arrays = {k: np.array(f[k]) for k in f.keys()}
            attrs = {}
            for k, v in f.attrs.items():
                if isinstance(v, bytes):
                    v = v.decode()
                if isinstance(v, str) and v[:1] in "[{":
                    try:
                        v = json.loads(v)
                    except ValueError:
                        pass
                attrs[k] = v
    except (OSError, KeyError) as e:
        raise ValueError(f"{path}: not a readable HDF5 history ({e})") from None
    return arrays, attrs
