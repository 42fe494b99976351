"""The soak's eight clients. Each is a thread that reconnects to whichever cupd serves now."""
import json
import random
import threading
import time
import traceback

from .wire import Closed, Connection, code_of, request

SHOT_PARAMS = {"iterations": 10, "timeout_s": 60}
# A shot of 10 iterations takes about a second; faults, a queue of readers and a loaded machine
# stretch that, and a reply later than this is a request never answered.
SHOT_REPLY_S = 90
CALL_REPLY_S = 30
OBSERVER_ADDRESS = "127.0.0.9"  # outside access.trusted: an observer
DELAYS_FS = (10, 150)  # within the simulated stage's reach (its soft limits start at its zero)


class Client(threading.Thread):
    source = None
    rcvbuf = None

    def __init__(self, name, lab, ledger, seed, results):
        super().__init__(name=name, daemon=True)
        self.lab, self.ledger, self.results = lab, ledger, results
        self.rng = random.Random(seed)

    def run(self):
        try:
            self.body()
        except Exception:
            self.ledger.violation(self.name, "the soak's client failed:\n" + traceback.format_exc())

    def stopping(self):
        return self.lab.stopping.is_set()

    def connect(self):
        """A connection to the current cupd, or None once stopping."""
        refused_since = None
        while not self.stopping():
            try:
                return Connection(self.lab, self.ledger, self.name, self.source, self.rcvbuf)
            except OSError as e:
                # Refused while cupd restarts; for long on a daemon that is up, a finding.
                now = time.monotonic()
                refused_since = refused_since or now
                if now - refused_since > 15 and self.lab.daemon.proc.poll() is None:
                    self.ledger.violation(self.name, f"cannot connect to cupd {self.lab.daemon.gen} "
                                          f"for 15 s: {e}")
                    refused_since = now
                time.sleep(0.2)
        return None

    def body(self):
        while not self.stopping():
            conn = self.connect()
            if conn is None:
                return
            try:
                self.work(conn)
                conn.settle("closed by the soak at the end")
            except Closed as e:
                conn.settle(str(e))
                if not self.stopping():
                    # Whichever daemon comes next: give a restart a moment before retrying.
                    self.lab.wait_for_new(conn.gen, 1.0)

    def pause(self, lo, hi):
        self.lab.stopping.wait(self.rng.uniform(lo, hi))


class Operator(Client):
    """Takes shots; with sweeps set, also runs a 3-point sweep every so often."""

    def __init__(self, *a, sweeps=False, **kw):
        super().__init__(*a, **kw)
        self.sweeps = sweeps
        self.sweep_id = None
        self.last_sweep = 0.0

    def work(self, conn):
        while not self.stopping():
            if self.sweep_id:
                self.follow_sweep(conn)
            elif self.sweeps and time.monotonic() - self.last_sweep > 25:
                self.start_sweep(conn)
            else:
                self.shot(conn)

    def shot(self, conn):
        params = dict(SHOT_PARAMS, delay_fs=round(self.rng.uniform(*DELAYS_FS), 1),
                      label=f"soak {self.name}")
        r = conn.call("shot.acquire", params, SHOT_REPLY_S)
        if "result" in r:
            self.results.shot_done(r["result"].get("shot_id"), r["result"].get("file"), self.name)
        elif code_of(r) == -32003:  # busy: another job holds the instruments
            self.pause(0.1, 0.6)
        else:
            self.pause(0.2, 0.5)

    def start_sweep(self, conn):
        delays = sorted(round(self.rng.uniform(*DELAYS_FS), 1) for _ in range(3))
        r = conn.call("sweep.start", dict(SHOT_PARAMS, delays_fs=delays), CALL_REPLY_S)
        if "result" in r:
            self.sweep_id = r["result"]["sweep_id"]
            self.results.count("sweeps started")
        else:
            self.pause(0.2, 0.8)
        self.last_sweep = time.monotonic()

    def follow_sweep(self, conn):
        r = conn.call("sweep.get", {"sweep_id": self.sweep_id}, CALL_REPLY_S)
        if "result" not in r:
            self.ledger.violation(self.name, f"sweep.get of sweep {self.sweep_id} it started: {r}")
            self.sweep_id = None
            return
        sweep = r["result"]
        for point in sweep.get("points", []):
            for shot_id, f in zip(point.get("shot_ids", []), point.get("files", [])):
                self.results.shot_done(shot_id, f, self.name + " sweep")
        state = sweep.get("state")
        if state == "interrupted":  # cupd was killed under it: resume where it stopped
            r = conn.call("sweep.resume", {"sweep_id": self.sweep_id}, CALL_REPLY_S)
            if "result" in r:
                self.results.count("sweeps resumed")
        elif state in ("done", "aborted", "failed"):
            self.results.count(f"sweeps {state}")
            self.sweep_id = None
            return
        self.pause(0.3, 0.6)

    def body(self):
        super().body()
        if self.sweep_id:
            # The sweep must not outlive the soak's load: stop it and read its last state.
            try:
                conn = Connection(self.lab, self.ledger, self.name)
            except OSError as e:
                self.ledger.violation(self.name, f"cannot connect to stop sweep {self.sweep_id}: {e}")
                return
            try:
                conn.call("sweep.stop", {"sweep_id": self.sweep_id}, CALL_REPLY_S)
                while True:
                    sweep = conn.call("sweep.get", {"sweep_id": self.sweep_id}, CALL_REPLY_S)
                    sweep = sweep.get("result", {})
                    for point in sweep.get("points", []):
                        for shot_id, f in zip(point.get("shot_ids", []), point.get("files", [])):
                            self.results.shot_done(shot_id, f, self.name + " sweep")
                    if sweep.get("state") not in ("running", None):
                        self.results.count(f"sweeps {sweep.get('state')}")
                        break
                    time.sleep(0.3)
                conn.settle("closed by the soak at the end")
            except Closed as e:
                conn.settle(str(e))


class Observer(Client):
    """Reads everything an observer may read, pipelined; one also follows shot events."""
    source = OBSERVER_ADDRESS

    def __init__(self, *a, monitor=False, **kw):
        super().__init__(*a, **kw)
        self.monitor = monitor
        self.devices = ["camera"]

    def work(self, conn):
        if self.monitor:
            # The record of which shots were in flight when cupd was killed.
            conn.on_event = self.lab.on_shot_event
            conn.call("events.subscribe", {"topics": ["shot.started", "shot.done", "shot.failed"]},
                      CALL_REPLY_S)
        r = conn.call("devices.list", None, CALL_REPLY_S)
        if "result" in r:
            self.devices = [d["name"] for d in r["result"]] or self.devices
        rounds = 0
        while not self.stopping():
            rounds += 1
            first = [conn.send(request(m, p)) for m, p in (
                ("shot.list", {"limit": 20}), ("system.status", None), ("stage.get", None),
                ("sweep.list", {"limit": 5}), ("devices.get", {"name": self.rng.choice(self.devices)}))]
            replies = conn.wait(first, CALL_REPLY_S)
            shots = replies[first[0]].get("result") or []
            if shots:
                shot_id = self.rng.choice(shots)["shot_id"]
                ids = [conn.send(request("shot.get", {"shot_id": shot_id})),
                       conn.send(request("shot.data", {"shot_id": shot_id, "item": "raw"}))]
                conn.wait(ids, CALL_REPLY_S)
            if rounds % 10 == 0:
                # An observer must be refused what only operators may do.
                conn.call("sim.inject_fault", {"device": "stage", "fault": "latency_ms", "value": 1,
                                               "count": 1}, CALL_REPLY_S, expect_code=-32005)
            self.pause(0.05, 0.3)


class Subscriber(Client):
    """Subscribes to every topic and never reads: cupd's queue for it must bound itself."""
    rcvbuf = 4096

    def body(self):
        while not self.stopping():
            conn = self.connect()
            if conn is None:
                return
            try:
                conn.send_unread(request("events.subscribe", {"topics": ["*"]}))
            except Closed:
                pass
            # Held open, unread, until this cupd is gone.
            self.lab.wait_for_new(conn.gen, 1e9)
            conn.close()


class Leaver(Client):
    """Starts a shot and goes away before its reply, sometimes with a reset."""

    def body(self):
        while not self.stopping():
            conn = self.connect()
            if conn is None:
                return
            try:
                conn.send_unread(request("shot.acquire", dict(
                    SHOT_PARAMS, delay_fs=round(self.rng.uniform(*DELAYS_FS), 1), label="soak leaver")))
                self.pause(0.05, 1.2)
            except Closed:
                pass
            conn.close(reset=self.rng.random() < 0.5)
            self.results.count("shots abandoned mid-flight")
            self.pause(0.5, 2.5)


class FaultInjector(Client):
    """Makes the simulated instruments misbehave, a few calls at a time, and clears them."""
    FAULTS = {
        "camera": [("latency_ms", {"value": 200, "count": 3}), ("drop_frames", {"count": 1})],
        "stage": [("latency_ms", {"value": 200, "count": 3}), ("protocol_error", {"count": 1}),
                  ("stale_reply", {"count": 1})],
        "streak": [("latency_ms", {"value": 200, "count": 3}), ("protocol_error", {"count": 1}),
                   ("stale_reply", {"count": 1})],
        "dmd": [("latency_ms", {"value": 200, "count": 3}), ("protocol_error", {"count": 1}),
                ("stale_reply", {"count": 1})],
    }

    def work(self, conn):
        while not self.stopping():
            self.reconnect_lost(conn)
            device = self.rng.choice(sorted(self.FAULTS))
            fault, extra = self.rng.choice(self.FAULTS[device])
            r = conn.call("sim.inject_fault", dict(extra, device=device, fault=fault), CALL_REPLY_S)
            if "result" in r:
                self.results.count(f"faults injected: {device} {fault}")
            else:
                self.ledger.violation(self.name, f"sim.inject_fault {device} {fault} refused: "
                                      f"{json.dumps(r.get('error'))[:300]}")
            self.pause(2, 5)
            if self.rng.random() < 0.5:
                conn.call("sim.clear_faults", {"device": device}, CALL_REPLY_S)
                self.results.count("faults cleared")
        conn.call("sim.clear_faults", None, CALL_REPLY_S)

    def reconnect_lost(self, conn):
        # A fault can outlast a driver's reconnect attempts; a disconnected device then waits
        # for devices.connect, as an operator would call it.
        r = conn.call("system.status", None, CALL_REPLY_S)
        for name, state in sorted((r.get("result") or {}).get("devices", {}).items()):
            if state == "disconnected":
                c = conn.call("devices.connect", {"name": name}, CALL_REPLY_S)
                self.results.count("devices.connect after a fault" + ("" if "result" in c else " refused"))


class Fuzzer(Client):
    """Sends what a broken or hostile client would; each probe must get exactly its replies."""

    def __init__(self, *a, line_bytes, **kw):
        super().__init__(*a, **kw)
        self.line_bytes = line_bytes

    def work(self, conn):
        probes = [self.malformed, self.wrong_version, self.no_method, self.method_not_string,
                  self.bad_id, self.scalar, self.empty_batch, self.unknown_method, self.bad_params,
                  self.deep_nesting, self.deep_params, self.big_batch, self.good_batch,
                  self.notification, self.invalid_utf8_method, self.invalid_utf8_param]
        n = 0
        while not self.stopping():
            n += 1
            if n % 25 == 0:
                self.oversized(conn)  # ends the connection
                return
            self.rng.choice(probes)(conn)
            self.results.count("fuzz probes")
            self.pause(0.02, 0.15)
        self.ping(conn)

    def probe(self, conn, data, expects, timeout=CALL_REPLY_S):
        conn.send_raw(data, expects)
        return conn.wait([k for k, *_ in expects], timeout)

    def ping(self, conn):
        # A valid request after a probe: any stray reply to the probe comes before its reply.
        conn.call("system.info", None, CALL_REPLY_S)

    def with_id(self, conn, text_fn, method, null_ok=True, expect_code=None):
        rid = request("x")["id"]
        data = text_fn(json.dumps(rid)).encode() + b"\n"
        self.probe(conn, data, [(rid, method, null_ok, expect_code)])

    def malformed(self, conn):
        k = conn.anon_key()
        cut = self.rng.choice(['{"jsonrpc":"2.0","id":', '{"jsonrpc":"2.0" "id":1}', "{'a':1}", "[1,2",
                               '{"method":"system.info",}', "nul", '"unterminated'])
        self.probe(conn, cut.encode() + b"\n", [(k, "malformed JSON", True, -32700)])

    def wrong_version(self, conn):
        self.with_id(conn, lambda i: f'{{"jsonrpc":"1.0","id":{i},"method":"system.info"}}',
                     "jsonrpc 1.0", expect_code=-32600)

    def no_method(self, conn):
        self.with_id(conn, lambda i: f'{{"jsonrpc":"2.0","id":{i}}}', "no method", expect_code=-32600)

    def method_not_string(self, conn):
        self.with_id(conn, lambda i: f'{{"jsonrpc":"2.0","id":{i},"method":7}}', "method 7",
                     expect_code=-32600)

    def bad_id(self, conn):
        k = conn.anon_key()
        self.probe(conn, b'{"jsonrpc":"2.0","id":{"an":"object"},"method":"system.info"}\n',
                   [(k, "object id", True, -32600)])

    def scalar(self, conn):
        k = conn.anon_key()
        self.probe(conn, self.rng.choice([b"42", b'"text"', b"null", b"true"]) + b"\n",
                   [(k, "scalar request", True, -32600)])

    def empty_batch(self, conn):
        k = conn.anon_key()
        self.probe(conn, b"[]\n", [(k, "empty batch", True, -32600)])

    def unknown_method(self, conn):
        self.with_id(conn, lambda i: f'{{"jsonrpc":"2.0","id":{i},"method":"no.such_method"}}',
                     "no.such_method", null_ok=False, expect_code=-32601)

    def bad_params(self, conn):
        params = self.rng.choice([
            ("shot.get", {"shot_id": "x" * 5000}), ("shot.acquire", {"iterations": "ten"}),
            ("shot.list", {"limit": -1}), ("sweep.start", {"delays_fs": []}),
            ("sim.inject_fault", {"device": "laser", "fault": "latency_ms"}),
            ("shot.acquire", {"iterations": 10 ** 9}), ("stage.get", [1, 2, 3])])
        r = request(*params)
        data = (json.dumps(r) + "\n").encode()
        self.probe(conn, data, [(r["id"], params[0] + " with bad params", False, None)])

    def deep_nesting(self, conn):
        k = conn.anon_key()
        depth = self.rng.choice([1000, 100000])
        self.probe(conn, b"[" * depth + b"]" * depth + b"\n", [(k, f"arrays nested {depth} deep", True, None)])

    def deep_params(self, conn):
        depth = self.rng.choice([200, 20000])
        self.with_id(conn, lambda i: f'{{"jsonrpc":"2.0","id":{i},"method":"system.info",'
                     f'"params":{{"a":{"[" * depth}{"]" * depth}}}}}', f"params nested {depth} deep")

    def big_batch(self, conn):
        k = conn.anon_key()
        batch = [request("system.status") for _ in range(101)]  # max_batch is 100
        label = f"batch of 101 (ids {batch[0]['id']!r}..{batch[-1]['id']!r})"
        conn.forbidden.update((m["id"], label) for m in batch)
        self.probe(conn, (json.dumps(batch) + "\n").encode(), [(k, "batch of 101", True, -32600)])

    def good_batch(self, conn):
        batch = [request("system.status"), request("stage.get"), request("no.such_method"),
                 {"jsonrpc": "2.0", "method": "system.info"}]  # the notification gets no reply
        self.probe(conn, (json.dumps(batch) + "\n").encode(),
                   [(m["id"], "batch: " + m["method"], False, None) for m in batch if "id" in m])

    def notification(self, conn):
        conn.send_raw(b'{"jsonrpc":"2.0","method":"system.status"}\n', [])
        self.ping(conn)

    def invalid_utf8_method(self, conn):
        rid = request("x")["id"]
        data = b'{"jsonrpc":"2.0","id":' + json.dumps(rid).encode() + b',"method":"system.\xff\xfeinfo"}\n'
        self.probe(conn, data, [(rid, "method name not UTF-8", True, None)])

    def invalid_utf8_param(self, conn):
        rid = request("x")["id"]
        data = (b'{"jsonrpc":"2.0","id":' + json.dumps(rid).encode() +
                b',"method":"shot.get","params":{"shot_id":"\xc3\x28\xa0\xa1"}}\n')
        self.probe(conn, data, [(rid, "shot_id not UTF-8", True, None)])

    def oversized(self, conn):
        k = conn.anon_key()
        head = b'{"jsonrpc":"2.0","id":1,"method":"system.info","params":{"pad":"'
        data = head + b"x" * (self.line_bytes + 4096) + b'"}}\n'
        self.results.count("fuzz probes")
        try:
            conn.send_raw(data, [(k, "line over limits.line_bytes", True, -32600)])
        except Closed:
            pass  # cupd may close before it has read it all; its reply may still be there
        conn.open = True
        conn.wait([k], CALL_REPLY_S)
        if not conn.expect_close(10):
            self.ledger.violation(self.name, "a line over limits.line_bytes: the connection was "
                                  "still open 10 s after the error")
        conn.settle("closed after the oversized line")
