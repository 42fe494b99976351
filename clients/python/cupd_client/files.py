"""Opening a shot's HDF5 file (README, "Shot files") with h5py, when it is installed."""

import os
from typing import Any, Dict, Union


def open_shot_file(shot: Union[str, "os.PathLike[str]", Dict[str, Any]]) -> Any:
    """``shot`` is a shot summary (its ``file``) or a path; returns ``h5py.File`` opened
    read-only (use it in a ``with`` block). Datasets: /raw, /mask, /cube, /analysis/...;
    attributes: ``summary`` (JSON) and each summary scalar by its dotted name."""
    try:
        import h5py
    except ImportError as e:
        raise ImportError("open_shot_file needs h5py (Debian: apt install python3-h5py; "
                          "or pip install h5py). Without it, Client.shot_array() fetches "
                          "the same arrays over the socket.") from e
    if isinstance(shot, dict):
        if not shot.get("file"):
            raise ValueError(f"shot {shot.get('shot_id', '?')} has no file (acquired with save=false?)")
        path = shot["file"]
    else:
        path = os.fspath(shot)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file here. The shot files lie in cupd's data dir "
                                "on the daemon's machine; from elsewhere use Client.shot_array().")
    return h5py.File(path, "r")
