"""One connection to cupd: newline-delimited JSON-RPC 2.0 over TCP or a Unix socket.

cupd interleaves event notifications with replies on the same socket, and a script may call
from several threads at once, so one reader thread owns the receiving side: it routes each
reply to the call waiting for its ``id`` and hands each event to the listeners (event streams)
of this connection. Sending is serialised by a lock; calls are pipelined (many may be in
flight). Thread-safe.

A broken line from cupd (not JSON, not UTF-8, nested past what the parser takes, an event
whose params are no object) is skipped, logged on the ``cupd_client`` logger and counted
(``skipped``); so is a listener that raises. Neither ends the connection: the next reply or
event is delivered. Only a line over ``reply_limit`` does, since it cannot be skipped safely.
"""

import itertools
import json
import logging
import socket
import threading
from typing import Any, Callable, Dict, List, Optional

from .errors import CallTimeout, ConnectionLost, TransportError, error_from_response

# Replies can be large (shot.data of a whole cube is ~11 MB of base64): far above the daemon's
# own request limit, yet bounded, so that a broken peer cannot fill this process's memory.
DEFAULT_REPLY_LIMIT = 256 * 1024 * 1024
# How many skipped lines are logged one by one; after that only every 1000th (all are counted).
_LOGGED_SKIPS = 10

_log = logging.getLogger("cupd_client")


class _Pending:
    __slots__ = ("method", "done", "reply")

    def __init__(self, method: str):
        self.method = method
        self.done = threading.Event()
        self.reply: Optional[Dict[str, Any]] = None


class Connection:
    def __init__(self, sock: socket.socket, peer: str, reply_limit: int = DEFAULT_REPLY_LIMIT):
        self.peer = peer
        self._sock = sock
        self._reply_limit = reply_limit
        self._send_lock = threading.Lock()
        self._state_lock = threading.Lock()
        self._pending: Dict[int, _Pending] = {}
        self._ids = itertools.count(1)
        self._listeners: List[Callable[[Optional[Dict[str, Any]]], None]] = []
        self._lost: Optional[TransportError] = None
        self.skipped = 0  # lines and events from cupd that could not be used (see above)
        self.last_skipped: Optional[str] = None  # why the last one was
        self._reader = threading.Thread(target=self._read_loop, name=f"cupd-reader {peer}", daemon=True)
        self._reader.start()

    @classmethod
    def open_tcp(cls, host: str, port: int, timeout: float, source_address: Optional[str] = None) -> "Connection":
        try:
            sock = socket.create_connection((host, port), timeout=timeout,
                                            source_address=(source_address, 0) if source_address else None)
        except OSError as e:
            raise TransportError(f"cannot connect to cupd at {host}:{port}: {e.strerror or e} "
                                 f"(is cupd running? ./scripts/run starts it)") from e
        sock.settimeout(None)  # the reader blocks; calls have their own deadlines
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return cls(sock, f"{host}:{port}")

    @classmethod
    def open_unix(cls, path: str, timeout: float) -> "Connection":
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.settimeout(timeout)
        try:
            sock.connect(path)
        except OSError as e:
            sock.close()
            raise TransportError(f"cannot connect to cupd at unix:{path}: {e.strerror or e}") from e
        sock.settimeout(None)
        return cls(sock, f"unix:{path}")

    # --- calls -------------------------------------------------------------------------------

    def call(self, method: str, params: Any, timeout: Optional[float]) -> Any:
        """Sends one request and waits for its reply: the result, or the error raised as its
        exception class. No reply within ``timeout`` seconds is CallTimeout."""
        pending = _Pending(method)
        with self._state_lock:
            if self._lost is not None:
                raise ConnectionLost(f"{method}: {self._lost}")
            call_id = next(self._ids)
            self._pending[call_id] = pending
            skipped_before = self.skipped
        message = {"jsonrpc": "2.0", "id": call_id, "method": method}
        if params is not None:
            message["params"] = params
        try:
            self._send(message)
        except BaseException:
            with self._state_lock:
                self._pending.pop(call_id, None)
            raise
        if not pending.done.wait(timeout):
            with self._state_lock:
                self._pending.pop(call_id, None)
            if not pending.done.is_set():
                skipped = self.skipped - skipped_before
                meanwhile = (f"; meanwhile it sent {skipped} line(s) the client could not read "
                             f"(the last: {self.last_skipped})") if skipped else ""
                raise CallTimeout(f"{method}: no answer from cupd ({self.peer}) within {timeout:g} s; "
                                  f"the call may still be running there{meanwhile}")
        reply = pending.reply
        if reply is None:  # the connection ended while waiting
            raise ConnectionLost(f"{method}: {self._lost}")
        if "error" in reply:
            raise error_from_response(reply["error"], method)
        return reply.get("result")

    def notify(self, method: str, params: Any = None) -> None:
        """A notification (no id): cupd runs it and sends no reply."""
        message = {"jsonrpc": "2.0", "method": method}
        if params is not None:
            message["params"] = params
        self._send(message)

    def _send(self, message: Dict[str, Any]) -> None:
        line = json.dumps(message, separators=(",", ":"), allow_nan=False).encode() + b"\n"
        with self._send_lock:
            if self._lost is not None:
                raise ConnectionLost(f"{message.get('method')}: {self._lost}")
            try:
                self._sock.sendall(line)
            except OSError as e:
                raise ConnectionLost(f"{message.get('method')}: sending to {self.peer} failed: {e}") from e

    # --- events ------------------------------------------------------------------------------

    def add_listener(self, listener: Callable[[Optional[Dict[str, Any]]], None]) -> None:
        """``listener(params)`` runs on the reader thread for each event (it must be quick), and
        once with None when the connection ends."""
        with self._state_lock:
            ended = self._lost is not None
            if not ended:
                self._listeners.append(listener)
        if ended:
            listener(None)

    def remove_listener(self, listener: Callable[[Optional[Dict[str, Any]]], None]) -> None:
        with self._state_lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    # --- lifetime ----------------------------------------------------------------------------

    @property
    def closed(self) -> bool:
        return self._lost is not None

    def close(self) -> None:
        try:
            self._sock.shutdown(socket.SHUT_RDWR)  # wakes the reader
        except OSError:
            pass
        if threading.current_thread() is not self._reader:
            self._reader.join(5.0)
        self._sock.close()

    def _read_loop(self) -> None:
        buffer = bytearray()
        scanned = 0  # bytes of buffer known to hold no newline: each byte is looked at once
        why = "cupd closed the connection"
        try:
            while True:
                chunk = self._sock.recv(1 << 20)
                if not chunk:
                    break
                start = 0
                buffer += chunk
                while True:
                    end = buffer.find(b"\n", max(start, scanned))
                    if end < 0:
                        break
                    line = bytes(buffer[start:end])
                    start = end + 1
                    if line.strip():
                        self._dispatch(line)
                del buffer[:start]
                scanned = len(buffer)
                if len(buffer) > self._reply_limit:
                    why = f"a reply from {self.peer} exceeded {self._reply_limit} bytes"
                    break
        except OSError as e:
            why = f"connection to {self.peer} lost: {e}"
        except Exception as e:  # a bug here must end the calls waiting, not hang them
            why = f"reading from {self.peer} failed: {e!r}"
        self._end(ConnectionLost(why))

    def _skip(self, why: str) -> None:
        with self._state_lock:
            self.skipped += 1
            self.last_skipped = why
            count = self.skipped
        if count <= _LOGGED_SKIPS or count % 1000 == 0:
            more = f" ({count} so far)" if count > 1 else ""
            _log.warning("skipped a line from %s: %s%s", self.peer, why, more)

    def _dispatch(self, line: bytes) -> None:
        try:
            message = json.loads(line)
        except (ValueError, RecursionError) as e:  # UnicodeDecodeError is a ValueError
            self._skip(f"not JSON ({type(e).__name__}: {str(e)[:200]})")
            return
        items = message if isinstance(message, list) else [message]
        if not any(isinstance(item, dict) for item in items):
            self._skip(f"not a JSON-RPC message (a JSON {type(message).__name__})")
            return
        for item in items:
            if not isinstance(item, dict):
                continue
            if item.get("method") == "event" and "id" not in item:
                params = item.get("params")
                if not isinstance(params, dict):
                    self._skip(f"an event whose params are not an object ({type(params).__name__})")
                    continue
                with self._state_lock:
                    listeners = list(self._listeners)
                for listener in listeners:
                    try:
                        listener(params)
                    except Exception as e:  # one listener's failure is not the connection's
                        self._skip(f"an event listener failed: {e!r}")
                continue
            reply_id = item.get("id")
            with self._state_lock:  # an int, not a bool: true is not call 1
                pending = self._pending.pop(reply_id, None) if type(reply_id) is int else None
            if pending is not None:
                pending.reply = item
                pending.done.set()
            # A reply without a waiting call (its caller timed out, or an id-less error such as
            # the answer to an oversized line) has no one to go to.

    def _end(self, why: TransportError) -> None:
        with self._state_lock:
            if self._lost is None:
                self._lost = why
            pending = list(self._pending.values())
            self._pending.clear()
            listeners = list(self._listeners)
            self._listeners.clear()
        for p in pending:
            p.done.set()
        for listener in listeners:
            listener(None)
