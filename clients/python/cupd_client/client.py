"""``Client``: one connection to cupd with one Python method per API method.

The methods are made at connect time from the daemon's own ``rpc.discover`` document, so the
client always offers exactly what the daemon it talks to serves (``shot.acquire`` becomes
``client.shot_acquire(delay_fs=30)``, with the daemon's parameter list as its signature and its
summary as its docstring). Params go by name; positional arguments are taken in the order
``rpc.discover`` lists them. The daemon checks them and answers a bad one with InvalidParams
naming the field.

On top: ``events()`` (event streams), ``login()``, ``shot()``, ``sweep()`` (blocks, calls back
per point), and data helpers (``shot_array``, ``open_shot_file``). Thread-safe: calls from
several threads are pipelined on the one connection.
"""

import inspect
import os
import threading
import time
import warnings
from typing import Any, Callable, Dict, Iterable, List, Optional

from . import arrays
from .errors import CallTimeout, ConnectionLost, SweepFailed
from .events import Event, EventStream
from .names import param_api_name, param_python_name, python_name
from .transport import Connection

DEFAULT_PORT = 7287
# sweep.get states in which a sweep has not ended: it runs, or waits paused for a resume.
# (interrupted means the daemon went away mid-sweep; done, aborted and failed are final.)
_SWEEP_ACTIVE = frozenset({"running", "paused"})


class Client:
    """``Client(host, port)`` or ``Client(unix=path)``.

    ``timeout`` is the default deadline of a call in seconds (each generated method also takes
    ``_timeout=``); ``token``/``token_file`` log in (auth.login) right after connecting;
    ``source_address`` is the local address to connect from.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, *, unix: Optional[str] = None,
                 timeout: float = 60.0, connect_timeout: float = 5.0, token: Optional[str] = None,
                 token_file: Optional[str] = None, source_address: Optional[str] = None):
        self.timeout = timeout
        if unix is not None:
            self._conn = Connection.open_unix(unix, connect_timeout)
        else:
            self._conn = Connection.open_tcp(host, int(port), connect_timeout, source_address)
        self._streams: List[EventStream] = []
        self._streams_lock = threading.Lock()
        self.methods: Dict[str, str] = {}  # Python name → API name
        self.method_specs: Dict[str, Dict[str, Any]] = {}  # API name → its OpenRPC entry
        self.role: Optional[str] = None
        try:
            self._generate_methods(self.call("rpc.discover", timeout=connect_timeout + timeout))
            if token is not None or token_file is not None:
                self.login(token=token, token_file=token_file)
        except BaseException:
            self._conn.close()
            raise

    # --- plain calls -------------------------------------------------------------------------

    def call(self, method: str, params: Optional[Dict[str, Any]] = None, *, timeout: Optional[float] = None) -> Any:
        """Calls ``method`` (its API name) with params by name; returns its result or raises the
        error's exception class (errors.py)."""
        return self._conn.call(method, params if params is not None else {},
                               self.timeout if timeout is None else timeout)

    def notify(self, method: str, params: Optional[Dict[str, Any]] = None) -> None:
        self._conn.notify(method, params)

    def close(self) -> None:
        with self._streams_lock:
            streams = list(self._streams)
        for s in streams:
            s._push(None)
        self._conn.close()

    @property
    def closed(self) -> bool:
        return self._conn.closed

    @property
    def skipped_messages(self) -> int:
        """Lines and events from cupd skipped so far because they could not be used (not JSON,
        an event whose params are no object, a listener that raised); each is logged on the
        ``cupd_client`` logger. None of them ends the connection."""
        return self._conn.skipped

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __dir__(self) -> Iterable[str]:
        return sorted(set(super().__dir__()) | set(self.methods))

    def _generate_methods(self, document: Any) -> None:
        """One method per entry of ``rpc.discover``. An entry whose Python name is one of this
        client's own (``close``, ``call``, ``timeout``, ``_conn``: anything of the class or the
        instance, or private), is taken already, or is malformed, becomes no method: a warning
        says so, and ``call()`` still reaches it by its API name."""
        specs = document.get("methods") if isinstance(document, dict) else None
        if not isinstance(specs, list):
            warnings.warn(f"cupd's rpc.discover holds no method list ({type(specs).__name__}); "
                          "the client has no generated methods: use client.call()", RuntimeWarning, stacklevel=3)
            return
        own = set(dir(type(self))) | set(vars(self))
        for spec in specs:
            problem = _spec_problem(spec)
            if problem:
                warnings.warn(f"cupd's rpc.discover lists {_short(spec)}: {problem}; it gets no method",
                              RuntimeWarning, stacklevel=3)
                continue
            api = spec["name"]
            self.method_specs.setdefault(api, spec)
            py = python_name(api)
            if py in own or py.startswith("_") or not py.isidentifier():
                why = "one of the client's own attributes" if py in own or py.startswith("_") else "no Python name"
                warnings.warn(f"cupd method {api!r} maps to Python name {py!r}, {why}: it gets no method "
                              f"of its own; client.call({api!r}, ...) reaches it", RuntimeWarning, stacklevel=3)
                continue
            if py in self.methods:
                if self.methods[py] != api:
                    warnings.warn(f"cupd methods {self.methods[py]!r} and {api!r} both map to Python name "
                                  f"{py!r}: it stays {self.methods[py]!r}'s; client.call({api!r}, ...) reaches "
                                  "the other", RuntimeWarning, stacklevel=3)
                continue
            self.methods[py] = api
            setattr(self, py, self._make_method(api, py, spec))

    def _make_method(self, api: str, py: str, spec: Dict[str, Any]) -> Callable[..., Any]:
        params = [p["name"] for p in spec.get("params", [])]
        call = self.call

        def method(*args: Any, _timeout: Optional[float] = None, **kwargs: Any) -> Any:
            if len(args) > len(params):
                raise TypeError(f"{py}() takes at most {len(params)} positional arguments "
                                f"({', '.join(params) or 'none'}), got {len(args)}")
            values = {param_api_name(k): v for k, v in kwargs.items()}
            for name, value in zip(params, args):
                if name in values:
                    raise TypeError(f"{py}() got {name!r} both by position and by name")
                values[name] = value
            return call(api, values, timeout=_timeout)

        method.__name__ = py
        method.__qualname__ = f"Client.{py}"
        method.__doc__ = _docstring(api, spec)
        try:
            signature = [inspect.Parameter(param_python_name(p["name"]), inspect.Parameter.KEYWORD_ONLY,
                                           default=inspect.Parameter.empty if p.get("required") else None)
                         for p in spec.get("params", [])]
            signature.append(inspect.Parameter("_timeout", inspect.Parameter.KEYWORD_ONLY, default=None))
            method.__signature__ = inspect.Signature(signature)  # type: ignore[attr-defined]
        except (ValueError, TypeError):
            pass  # a param name that is no Python identifier (or twice): no signature, the call goes as given
        return method

    # --- access ------------------------------------------------------------------------------

    def login(self, token: Optional[str] = None, token_file: Optional[str] = None) -> str:
        """auth.login with ``token`` or the first line of ``token_file`` (the file named by
        cupd's access.token_file); returns the role now held."""
        if token is None:
            if token_file is None:
                raise ValueError("login: give token or token_file")
            token = read_token(token_file)
        result = self.call("auth.login", {"token": token})
        self.role = result.get("role") if isinstance(result, dict) else None
        return self.role or ""

    # --- events ------------------------------------------------------------------------------

    def events(self, topics: Iterable[str] = ("*",), maxsize: int = 10000) -> EventStream:
        """Subscribes to ``topics`` (exact names, or ``*``) and returns a stream of Events:
        ``for event in client.events(["shot.done"]): ...``, or ``stream.next(timeout)``.
        Use it as a context manager (or close() it) to unsubscribe."""
        topics = [topics] if isinstance(topics, str) else list(topics)
        if not topics:
            raise ValueError("events: topics must name at least one topic (or '*')")
        stream = EventStream(topics, maxsize, self._close_stream)
        # Listening before subscribing: nothing sent between the two is lost.
        self._conn.add_listener(stream._push)
        with self._streams_lock:
            self._streams.append(stream)
        try:
            result = self.call("events.subscribe", {"topics": topics})
        except BaseException:
            stream.close()
            raise
        stream.snapshot = result.get("snapshot") if isinstance(result, dict) else None
        return stream

    def _close_stream(self, stream: EventStream) -> None:
        self._conn.remove_listener(stream._push)
        with self._streams_lock:
            if stream in self._streams:
                self._streams.remove(stream)
            still_wanted = set().union(*(s.topics for s in self._streams)) if self._streams else set()
        unwanted = [t for t in stream.topics if t not in still_wanted]
        if unwanted and not self._conn.closed:
            try:
                self.call("events.unsubscribe", {"topics": unwanted}, timeout=min(self.timeout, 10.0))
            except (ConnectionLost, CallTimeout):
                pass  # the connection is going anyway

    # --- shots -------------------------------------------------------------------------------

    def shot(self, **params: Any) -> Dict[str, Any]:
        """shot.acquire (waiting for it, unless ``wait=False``) → the shot summary
        (API.md, "shot.acquire"). The call's deadline is the shot's own ``timeout_s`` plus a
        margin, or ten minutes."""
        timeout = params.pop("_timeout", None)
        if timeout is None:
            timeout = float(params["timeout_s"]) + 30.0 if "timeout_s" in params else max(self.timeout, 600.0)
        values = {param_api_name(k): v for k, v in params.items()}
        return self.call("shot.acquire", values, timeout=timeout)

    def shot_array(self, shot_id: str, item: str = "raw", *, index: Optional[int] = None,
                   format: str = "npy") -> Any:
        """shot.data decoded: a numpy array (or ``arrays.Array`` without numpy) for npy, a
        ``PngImage`` for png."""
        params: Dict[str, Any] = {"shot_id": shot_id, "item": item, "format": format}
        if index is not None:
            params["index"] = index
        return arrays.decode_shot_data(self.call("shot.data", params))

    def save_shot_data(self, shot_id: str, item: str, path: str, *, index: Optional[int] = None,
                       format: str = "png") -> str:
        """Writes shot.data's payload as it is (a .png or .npy file) to ``path``."""
        params: Dict[str, Any] = {"shot_id": shot_id, "item": item, "format": format}
        if index is not None:
            params["index"] = index
        with open(path, "wb") as out:
            out.write(arrays.shot_data_bytes(self.call("shot.data", params)))
        return path

    def open_shot_file(self, shot: Any) -> Any:
        """The shot's HDF5 file opened read-only with h5py. ``shot`` is a summary, a shot id
        or a path. The file lies on the daemon's machine: this works where its data dir can be
        read; elsewhere use shot_array()."""
        from .files import open_shot_file
        if isinstance(shot, str) and not os.path.exists(shot) and not shot.endswith(".h5"):
            shot = self.call("shot.get", {"shot_id": shot})
        return open_shot_file(shot)

    # --- sweeps ------------------------------------------------------------------------------

    def sweep(self, progress: Optional[Callable[[Dict[str, Any]], None]] = None, *,
              timeout: Optional[float] = None, check: bool = True, poll_s: float = 5.0,
              **params: Any) -> Dict[str, Any]:
        """sweep.start with ``params`` (``delays_fs`` or ``start_fs``/``stop_fs``/``step_fs``,
        ``shots_per_point``, ``on_error``, shot params), then blocks until the sweep ends and
        returns its final sweep.get result (points and fit).

        ``progress(data)`` is called on this thread with each ``sweep.point`` event's data as
        points complete. ``timeout`` (seconds, default none) bounds the wait. A pause (from
        any client) is waited out: the sweep goes on when it is resumed. Ctrl-C stops the sweep
        (its current point is finished and kept) and re-raises. With ``check`` a sweep that ends
        other than ``done`` raises SweepFailed carrying the result. While nothing arrives for
        ``poll_s`` the state is read with sweep.get, so that a lost event never hangs the wait.
        """
        values = {param_api_name(k): v for k, v in params.items()}
        with self.events(["sweep.point", "sweep.state"]) as stream:
            sweep_id = self.call("sweep.start", values)["sweep_id"]
            return self._wait_sweep(stream, sweep_id, set(), progress, timeout, check, poll_s)

    def wait_sweep(self, sweep_id: str, progress: Optional[Callable[[Dict[str, Any]], None]] = None, *,
                   timeout: Optional[float] = None, check: bool = True, poll_s: float = 5.0) -> Dict[str, Any]:
        """Blocks until sweep ``sweep_id`` (e.g. just resumed with sweep_resume) ends, as
        sweep() does; ``progress`` sees only the points completed from now on."""
        with self.events(["sweep.point", "sweep.state"]) as stream:
            before = self.call("sweep.get", {"sweep_id": sweep_id})
            reported = {_point_key(p) for p in before.get("points", [])}
            return self._wait_sweep(stream, sweep_id, reported, progress, timeout, check, poll_s)

    def _wait_sweep(self, stream: EventStream, sweep_id: str, reported: set,
                    progress: Optional[Callable[[Dict[str, Any]], None]], timeout: Optional[float],
                    check: bool, poll_s: float) -> Dict[str, Any]:
        deadline = None if timeout is None else time.monotonic() + timeout
        try:
            while True:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise CallTimeout(f"sweep {sweep_id} still running after {timeout:g} s "
                                      "(it goes on in cupd; sweep.stop or sweep.abort ends it)")
                event = stream.next(poll_s if left is None else min(poll_s, left))
                if event is None and stream.ended:
                    raise ConnectionLost(f"sweep {sweep_id}: the connection to cupd ended")
                if event is not None and not _same_sweep(event, sweep_id):
                    continue
                if event is not None and event.topic == "sweep.point":
                    key = _point_key(event.data)
                    if key not in reported:
                        reported.add(key)
                        if progress is not None:
                            progress(event.data)
                    continue
                if event is not None and event.topic == "sweep.state" \
                        and event.data.get("state") in _SWEEP_ACTIVE:
                    continue
                # A state change, lost events, or silence: ask the daemon where it stands.
                result = self.call("sweep.get", {"sweep_id": sweep_id})
                if result.get("state") not in _SWEEP_ACTIVE:
                    break
        except KeyboardInterrupt:
            try:
                self.call("sweep.stop", {"sweep_id": sweep_id}, timeout=10.0)
            except Exception:
                pass  # it may have ended meanwhile; the interrupt is what matters
            raise
        # Points whose events were lost still reach progress, in order, before the result.
        if progress is not None:
            for point in result.get("points", []):
                if _point_key(point) not in reported:
                    reported.add(_point_key(point))
                    progress(point)
        if check and result.get("state") != "done":
            raise SweepFailed(result)
        return result


def _same_sweep(event: Event, sweep_id: Any) -> bool:
    other = event.data.get("sweep_id")
    return event.topic == "events.dropped" or other is None or other == sweep_id


def _point_key(point: Dict[str, Any]) -> Any:
    """What identifies a point both in a sweep.point event and in sweep.get's points: its
    index, else its delay (the event may carry the point itself, or nest it under ``point``)."""
    inner = point.get("point")
    if isinstance(inner, dict):
        point = inner
    if isinstance(point.get("index"), int):
        return ("index", point["index"])
    if "delay_fs" in point:
        return ("delay", point["delay_fs"])
    return ("object", id(point))


def read_token(path: str) -> str:
    """The token: the first line of ``path``, without surrounding whitespace."""
    try:
        with open(path, encoding="utf-8") as f:
            token = f.readline().strip()
    except OSError as e:
        raise ValueError(f"cannot read token_file {path!r}: {e.strerror or e}") from e
    if not token:
        raise ValueError(f"token_file {path!r} is empty: expected the token on its first line")
    return token


def _spec_problem(spec: Any) -> Optional[str]:
    """What makes an rpc.discover entry unusable for a generated method, or None."""
    if not isinstance(spec, dict):
        return "not an object"
    if not isinstance(spec.get("name"), str) or not spec["name"]:
        return "no name"
    params = spec.get("params", [])
    if not isinstance(params, list):
        return "params that are not a list"
    if not all(isinstance(p, dict) and isinstance(p.get("name"), str) for p in params):
        return "a param without a name"
    return None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _docstring(api: str, spec: Dict[str, Any]) -> str:
    lines = [f"{api}: {spec.get('summary') or spec.get('description') or ''}".rstrip()]
    for p in spec.get("params", []):
        schema = p.get("schema") if isinstance(p.get("schema"), dict) else {}
        enum = schema.get("enum")
        kind = schema.get("type") or ("one of " + ", ".join(map(str, enum)) if isinstance(enum, list) else "")
        need = "required" if p.get("required") else "optional"
        lines.append(f"  {param_python_name(p['name'])} ({kind}, {need}): {p.get('description', '')}".rstrip())
    return "\n".join(lines)
