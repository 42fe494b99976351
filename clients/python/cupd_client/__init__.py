"""cupd_client: the Python client of cupd's socket API (newline-delimited JSON-RPC 2.0).

    from cupd_client import Client
    with Client("127.0.0.1", 7287) as cupd:
        shot = cupd.shot(delay_fs=30)
        print(shot["analysis"]["omega_deg_per_ps"])

Standard library only; numpy, h5py and matplotlib are used when installed.
"""

from .arrays import Array, PngImage, decode_npy, decode_png, decode_shot_data
from .client import DEFAULT_PORT, Client, read_token
from .errors import (ERROR_CLASSES, Aborted, Busy, CallTimeout, ConnectionLost, CupdError, DeviceError,
                     DeviceFault, DeviceUnavailable, InternalError, InvalidParams, InvalidRequest,
                     InvalidState, LimitExceeded, Locked, MethodNotFound, NotFound, ParseError,
                     SweepFailed, Timeout, TransportError, Unauthorized, error_from_response)
from .events import Event, EventStream
from .files import open_shot_file
from .names import python_name

__version__ = "0.1.0"

__all__ = [
    "Client", "DEFAULT_PORT", "read_token", "Event", "EventStream", "open_shot_file", "python_name",
    "Array", "PngImage", "decode_npy", "decode_png", "decode_shot_data",
    "CupdError", "ParseError", "InvalidRequest", "MethodNotFound", "InvalidParams", "InternalError",
    "DeviceUnavailable", "DeviceFault", "DeviceError", "Busy", "NotFound", "Unauthorized", "Timeout",
    "InvalidState", "LimitExceeded", "Aborted", "Locked", "ERROR_CLASSES", "error_from_response",
    "TransportError", "ConnectionLost", "CallTimeout", "SweepFailed",
]
