"""Exceptions: one class per error code of the socket API (API.md, "Errors"), so that a lab
script can write ``except cupd_client.Busy`` instead of comparing numbers.

Each carries the daemon's ``code``, ``message`` and ``data`` (machine-readable detail: ``field``,
``expected`` and ``got`` for invalid params, ``job_id`` for busy, ...) and the ``method`` that
was called. Failures of the client itself (no connection, no answer in time) are
``TransportError``s, never an API error class, so that "cupd is unreachable" cannot be mistaken
for "cupd says the device is unavailable".
"""

from typing import Any, Dict, Optional, Type


class CupdError(Exception):
    """An error response from cupd. ``code`` is the JSON-RPC code; ``name`` its API name."""

    code: int = 0
    name: str = "error"

    def __init__(self, message: str, code: Optional[int] = None, data: Optional[Dict[str, Any]] = None,
                 method: Optional[str] = None):
        super().__init__(message)
        if code is not None:
            self.code = code
        self.message = message
        self.data: Dict[str, Any] = data if isinstance(data, dict) else ({} if data is None else {"value": data})
        self.method = method

    def __str__(self) -> str:
        where = f"{self.method}: " if self.method else ""
        detail = ", ".join(f"{k}={v!r}" for k, v in self.data.items())
        return f"{where}{self.message} [{self.code} {self.name}]" + (f" ({detail})" if detail else "")


# Standard JSON-RPC 2.0 codes.
class ParseError(CupdError):
    code, name = -32700, "parse_error"


class InvalidRequest(CupdError):
    code, name = -32600, "invalid_request"


class MethodNotFound(CupdError):
    code, name = -32601, "method_not_found"


class InvalidParams(CupdError, ValueError):
    code, name = -32602, "invalid_params"

    @property
    def field(self) -> Optional[str]:
        return self.data.get("field")


class InternalError(CupdError):
    code, name = -32603, "internal"


# cupd's own codes.
class DeviceUnavailable(CupdError):
    code, name = -32001, "device_unavailable"


class DeviceFault(CupdError):
    code, name = -32002, "device_fault"


class Busy(CupdError):
    code, name = -32003, "busy"

    @property
    def job_id(self) -> Optional[str]:
        return self.data.get("job_id")


class NotFound(CupdError, LookupError):
    code, name = -32004, "not_found"


class Unauthorized(CupdError, PermissionError):
    code, name = -32005, "unauthorized"


class Timeout(CupdError, TimeoutError):
    """cupd's own deadline for the call passed (−32006); compare CallTimeout."""

    code, name = -32006, "timeout"


class InvalidState(CupdError):
    code, name = -32007, "invalid_state"


class LimitExceeded(CupdError):
    code, name = -32008, "limit_exceeded"


class Aborted(CupdError):
    code, name = -32009, "aborted"


class Locked(CupdError):
    code, name = -32050, "locked"


DeviceError = DeviceFault  # the name some lab notes use

ERROR_CLASSES: Dict[int, Type[CupdError]] = {
    cls.code: cls
    for cls in (ParseError, InvalidRequest, MethodNotFound, InvalidParams, InternalError,
                DeviceUnavailable, DeviceFault, Busy, NotFound, Unauthorized, Timeout,
                InvalidState, LimitExceeded, Aborted, Locked)
}


def error_from_response(error: Any, method: Optional[str] = None) -> CupdError:
    """The exception for a JSON-RPC ``error`` member; an unknown code gives CupdError itself."""
    if not isinstance(error, dict):
        return CupdError(f"malformed error object: {error!r}", code=-32603, method=method)
    code = error.get("code")
    message = error.get("message") or "(no message)"
    cls = ERROR_CLASSES.get(code, CupdError) if isinstance(code, int) else CupdError
    return cls(str(message), code=code if isinstance(code, int) else None, data=error.get("data"),
               method=method)


class TransportError(ConnectionError):
    """The client's own failure: cannot connect, the connection was lost, a reply is unreadable."""


class ConnectionLost(TransportError):
    pass


class CallTimeout(TransportError, TimeoutError):
    """No answer from cupd within the call's timeout (the call may still run in the daemon)."""


class SweepFailed(Exception):
    """sweep() ended in a state other than ``done``; ``result`` is the final sweep.get result."""

    def __init__(self, result: Dict[str, Any]):
        self.result = result
        state = result.get("state")
        super().__init__(f"sweep {result.get('sweep_id', '?')} ended {state}: "
                         f"{result.get('done_points', '?')} of {result.get('total_points', '?')} points done"
                         + (f" ({result['error']})" if result.get("error") else ""))
