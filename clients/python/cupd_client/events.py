"""Event streams: what ``Client.events()`` returns.

A stream keeps the events of its topics in its own bounded queue, filled by the connection's
reader thread, so that a script can read them at its own pace while it goes on calling
methods on the same connection. A stream that is not read drops its oldest events once full and
counts them (``dropped``), like the daemon's own queues (API.md: ``events.dropped``).
Thread-safe.
"""

import collections
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Collection, Deque, Dict, Iterator, Optional


@dataclass(frozen=True)
class Event:
    topic: str
    seq: int
    time: str
    data: Dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_params(cls, params: Dict[str, Any]) -> "Event":
        """An event's params as cupd sends them; a field of the wrong type reads as missing
        (seq -1), a non-object ``data`` as ``{"value": data}``."""
        data = params.get("data")
        seq = params.get("seq")
        return cls(topic=str(params.get("topic", "")), seq=seq if type(seq) is int else -1,
                   time=str(params.get("time", "")), data=data if isinstance(data, dict) else {"value": data})


# Sent to every subscriber whatever it asked for: it says that events were lost.
ALWAYS_DELIVERED = frozenset({"events.dropped"})


class EventStream:
    def __init__(self, topics: Collection[str], maxsize: int, on_close: Callable[["EventStream"], None]):
        self.topics = frozenset(topics)
        self.snapshot: Optional[Dict[str, Any]] = None  # system.status when the stream began
        self.dropped = 0
        self._queue: Deque[Event] = collections.deque()
        self._maxsize = maxsize
        self._cond = threading.Condition()
        self._ended = False
        self._closed = False
        self._on_close = on_close

    def wants(self, topic: str) -> bool:
        return "*" in self.topics or topic in self.topics or topic in ALWAYS_DELIVERED

    # Called by the connection's reader thread; None means the connection ended.
    def _push(self, params: Optional[Dict[str, Any]]) -> None:
        with self._cond:
            if params is None:
                self._ended = True
            elif not isinstance(params, dict):
                return  # the connection skips these; a stream fed by hand does too
            else:
                event = Event.from_params(params)
                if not self.wants(event.topic):
                    return
                if len(self._queue) >= self._maxsize:
                    self._queue.popleft()
                    self.dropped += 1
                self._queue.append(event)
            self._cond.notify_all()

    def next(self, timeout: Optional[float] = None) -> Optional[Event]:
        """The next event, waiting up to ``timeout`` seconds (None: until one comes). None when
        the time ran out, or when the stream was closed or the connection ended with nothing
        left to read (``ended`` says which)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            while not self._queue:
                if self._ended or self._closed:
                    return None
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return None
                self._cond.wait(left)
            return self._queue.popleft()

    @property
    def ended(self) -> bool:
        """True once the stream can give no more events (closed, or the connection ended)."""
        with self._cond:
            return (self._ended or self._closed) and not self._queue

    def __iter__(self) -> Iterator[Event]:
        """Events as they come, until the stream is closed or the connection ends."""
        while True:
            event = self.next()
            if event is None:
                return
            yield event

    def close(self) -> None:
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self._cond.notify_all()
        self._on_close(self)

    def __enter__(self) -> "EventStream":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
