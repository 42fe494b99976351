"""One client connection to cupd, and the ledger that holds every reply to what was sent.

The ledger is the soak's point: each request carries an id unique over the whole run (across
connections and daemons), so a reply that comes twice, comes on the wrong connection, or never
comes is seen as such. Every socket operation has a deadline.
"""
import collections
import itertools
import json
import socket
import threading
import time

_ids = itertools.count(1)
_ids_lock = threading.Lock()


def new_id():
    with _ids_lock:
        n = next(_ids)
    # Strings and integers alternate: both are valid ids and the daemon must echo either as sent.
    return n if n % 2 else f"soak-{n}"


def request(method, params=None, rid=None):
    msg = {"jsonrpc": "2.0", "method": method, "id": new_id() if rid is None else rid}
    if params is not None:
        msg["params"] = params
    return msg


def reply_problem(msg):
    """Why msg is not a valid JSON-RPC 2.0 response, or None."""
    if not isinstance(msg, dict):
        return "not a JSON object"
    if msg.get("jsonrpc") != "2.0":
        return 'jsonrpc is not "2.0"'
    if "id" not in msg:
        return "no id"
    rid = msg["id"]
    if not (rid is None or isinstance(rid, str) or (isinstance(rid, int) and not isinstance(rid, bool))):
        return "id is neither string, integer nor null"
    if ("result" in msg) == ("error" in msg):
        return "not exactly one of result and error"
    if "error" in msg:
        e = msg["error"]
        if not isinstance(e, dict):
            return "error is not an object"
        if not isinstance(e.get("code"), int) or isinstance(e.get("code"), bool):
            return "error.code is not an integer"
        if not isinstance(e.get("message"), str):
            return "error.message is not a string"
    return None


def code_of(msg):
    return msg["error"]["code"] if "error" in msg else None


class Ledger:
    """Thread-safe tallies and the list of violated checks."""
    SHOW = 40  # violations printed as they happen and at the end; one fault can cause hundreds

    def __init__(self):
        self.lock = threading.Lock()
        self.answers = collections.Counter()  # id -> replies seen (1 is right)
        self.tally = collections.defaultdict(collections.Counter)  # client -> counter
        self.codes = collections.Counter()
        self.examples = {}  # (client, code) -> the first such error's method and message
        self.violations = []

    def violation(self, client, text):
        with self.lock:
            self.violations.append(f"{client}: {text}")
            shown = len(self.violations) <= self.SHOW
        if shown:
            print(f"  !! {client}: {text}", flush=True)

    def count(self, client, key, n=1):
        with self.lock:
            self.tally[client][key] += n


class Closed(Exception):
    """The connection ended (EOF, reset, or closed by us after a deadline passed)."""


class Pending:
    __slots__ = ("method", "sent", "null_ok", "expect_code")

    def __init__(self, method, null_ok, expect_code):
        self.method = method
        self.sent = time.monotonic()
        self.null_ok = null_ok
        self.expect_code = expect_code


class Connection:
    """A TCP connection with a line reader; requests may be pipelined.

    Thread-bound: one client thread owns it.
    """

    def __init__(self, lab, ledger, client, source=None, rcvbuf=None):
        self.lab, self.ledger, self.client = lab, ledger, client
        self.port, self.gen = lab.current()
        self.deaths_at_connect = lab.deaths
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            if rcvbuf:
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
            if source:
                self.sock.bind((source, 0))
            self.sock.settimeout(5)
            self.sock.connect(("127.0.0.1", self.port))
        except OSError:
            self.sock.close()
            raise
        self.buf = bytearray()
        self.pending = {}
        self.replies = {}
        self.on_event = None
        # Ids sent inside requests that must be refused whole (a batch over the limit): a reply
        # to one of them is one finding, not one per element.
        self.forbidden = {}
        self.forbidden_seen = set()
        self.anon = itertools.count()
        self.open = True

    # -- sending ---------------------------------------------------------------------------

    def send_raw(self, data, expects):
        """Sends bytes; expects: [(key, method, null_ok, expect_code)], a key per reply due."""
        for key, method, null_ok, expect_code in expects:
            self.pending[key] = Pending(method, null_ok, expect_code)
            self.ledger.count(self.client, "sent")
        try:
            self.sock.settimeout(10)
            self.sock.sendall(data)
        except OSError as e:
            raise Closed(f"send failed: {e}")

    def send(self, msg, null_ok=False, expect_code=None):
        line = (json.dumps(msg) + "\n").encode()
        self.send_raw(line, [(msg["id"], msg["method"], null_ok, expect_code)])
        return msg["id"]

    def send_unread(self, msg):
        """For the clients that never read: the request is counted, no reply is awaited."""
        self.ledger.count(self.client, "sent_unread")
        try:
            self.sock.settimeout(10)
            self.sock.sendall((json.dumps(msg) + "\n").encode())
        except OSError as e:
            raise Closed(f"send failed: {e}")

    def anon_key(self):
        """A key for a reply that can only come with id null (the request had no readable id)."""
        return ("anon", next(self.anon))

    # -- receiving -------------------------------------------------------------------------

    def wait(self, keys, timeout):
        """Reads until every key is answered; returns {key: reply}. Raises Closed."""
        own = time.monotonic() + timeout
        while any(k in self.pending for k in keys):
            # The end of the soak may bring the deadline forward while a reply is awaited.
            left = min(own, self.lab.hard_deadline) - time.monotonic()
            if left <= 0:
                late = [k for k in keys if k in self.pending]
                for k in late:
                    p = self.pending.pop(k)
                    self.ledger.count(self.client, "unanswered")
                    self.ledger.violation(
                        self.client, f"no reply to {p.method} (id {k!r}) within "
                        f"{time.monotonic() - p.sent:.0f} s (daemon {self.gen})")
                self.close()
                raise Closed("reply deadline passed")
            self._read_line(left)
        return {k: self.replies.pop(k) for k in keys if k in self.replies}

    def call(self, method, params=None, timeout=30, **kw):
        rid = self.send(request(method, params), **kw)
        return self.wait([rid], timeout)[rid]

    def expect_close(self, timeout):
        """True if the daemon closes the connection within timeout (nothing else may come)."""
        deadline = time.monotonic() + timeout
        try:
            while time.monotonic() < deadline:
                self._read_line(deadline - time.monotonic())
        except Closed:
            return True
        return False

    def _read_line(self, timeout):
        while True:
            nl = self.buf.find(b"\n")
            if nl >= 0:
                line = bytes(self.buf[:nl])
                del self.buf[:nl + 1]
                self._handle(line)
                return
            if not self.open:
                raise Closed("closed")
            try:
                self.sock.settimeout(max(0.01, min(timeout, 1.0)))
                chunk = self.sock.recv(1 << 20)
            except socket.timeout:
                timeout -= 1.0
                if timeout <= 0:
                    return
                continue
            except OSError as e:
                self.open = False
                raise Closed(f"recv failed: {e}")
            if not chunk:
                self.open = False
                if self.buf:
                    # A reply cut by the kill is one of those in flight at it; otherwise a finding.
                    if self.lab.died_since(self.gen, self.deaths_at_connect):
                        self.ledger.count(self.client, "cut_by_kill")
                    else:
                        self.ledger.violation(self.client, f"connection ended inside a line "
                                              f"({len(self.buf)} bytes without a newline)")
                raise Closed("EOF")
            self.buf += chunk

    def _handle(self, line):
        try:
            msg = json.loads(line.decode("utf-8"))
        except UnicodeDecodeError as e:
            self.ledger.violation(self.client, f"reply is not UTF-8 ({e}): {line[:200]!r}")
            return
        except ValueError as e:
            self.ledger.violation(self.client, f"reply is not JSON ({e}): {line[:200]!r}")
            return
        if isinstance(msg, list):
            if not msg:
                self.ledger.violation(self.client, "an empty array came as a reply")
            for m in msg:
                self._resolve(m)
        else:
            self._resolve(msg)

    def _resolve(self, msg):
        if isinstance(msg, dict) and msg.get("method") == "event" and "id" not in msg:
            params = msg.get("params")
            if not isinstance(params, dict) or not isinstance(params.get("topic"), str):
                self.ledger.violation(self.client, f"event without a topic: {str(msg)[:200]}")
            self.ledger.count(self.client, "events")
            if self.on_event:
                self.on_event(self.gen, params.get("topic"), params.get("data"))
            return
        problem = reply_problem(msg)
        if problem:
            self.ledger.violation(self.client, f"invalid JSON-RPC reply ({problem}): {str(msg)[:300]}")
            if not isinstance(msg, dict) or "id" not in msg:
                return
        rid = msg["id"]
        key = rid
        if rid is None:
            key = next((k for k, p in self.pending.items() if p.null_ok), None)
            if key is None:
                self.ledger.violation(self.client, f"a reply with id null that answers nothing sent: "
                                      f"{str(msg)[:300]}")
                return
        elif isinstance(rid, (str, int)) and rid in self.forbidden:
            label = self.forbidden.pop(rid)
            if label not in self.forbidden_seen:
                self.forbidden_seen.add(label)
                self.ledger.violation(self.client, f"{label}: a reply came for an element that must "
                                      f"not have run: {str(msg)[:200]}")
            return
        elif not isinstance(rid, (str, int)) or rid not in self.pending:
            with self.ledger.lock:
                seen = self.ledger.answers.get(rid if isinstance(rid, (str, int)) else None, 0)
            what = "a second reply" if seen else "a reply for an id this connection did not send"
            self.ledger.violation(self.client, f"{what} (id {rid!r}): {str(msg)[:300]}")
            return
        p = self.pending.pop(key)
        code = code_of(msg) if not problem else "invalid"
        with self.ledger.lock:
            if not isinstance(key, tuple):
                self.ledger.answers[key] += 1
            self.ledger.tally[self.client]["answered"] += 1
            self.ledger.tally[self.client]["errors" if code is not None else "results"] += 1
            self.ledger.codes[code if code is not None else "result"] += 1
            if code is not None:
                self.ledger.tally[self.client][code] += 1
                self.ledger.examples.setdefault(
                    (self.client, code), f"{p.method}: {str(msg['error'].get('message'))[:160]}")
        if p.expect_code is not None and code != p.expect_code:
            self.ledger.violation(self.client, f"{p.method}: expected error {p.expect_code}, got "
                                  f"{'a result' if code is None else code}: {str(msg)[:300]}")
        self.replies[key] = msg

    # -- ending ----------------------------------------------------------------------------

    def settle(self, why):
        """Accounts for what is still pending when the connection ended for reason why.

        Requests in flight when their daemon died (our SIGKILL, or a crash that the main loop
        reports itself) are counted apart; any other request left unanswered is a violation.
        """
        self.close()
        if not self.pending:
            return
        died = self.lab.died_since(self.gen, self.deaths_at_connect)
        for key, p in self.pending.items():
            if died:
                self.ledger.count(self.client, "lost_to_kill")
            else:
                self.ledger.count(self.client, "unanswered")
                self.ledger.violation(
                    self.client, f"connection ended ({why}) with {p.method} (id {key!r}) "
                    f"unanswered after {time.monotonic() - p.sent:.1f} s; daemon {self.gen} still up")
        self.pending.clear()

    def close(self, reset=False):
        if reset:
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\0\0\0\0\0\0\0")
            except OSError:
                pass
        self.open = False
        try:
            self.sock.close()
        except OSError:
            pass
