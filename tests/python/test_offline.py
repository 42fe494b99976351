"""The Python client without cupd: names, error classes against core's code list, the .npy
and PNG decoders against numpy and Pillow, the connection's routing against a scripted
server on loopback (replies out of order, events between replies, a lost connection), and a
broken server (methods named like the client's own attributes, bad event lines, PNG and .npy
payloads that would inflate far beyond what they declare)."""

import io
import json
import os
import re
import socket
import struct
import sys
import threading
import tracemalloc
import unittest
import warnings
import zlib

import cupd_client
from cupd_client import arrays, errors
from cupd_client.names import param_api_name, python_name

SOURCE_DIR = os.environ.get("CUP_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

try:
    import numpy as np
except ImportError:  # pragma: no cover
    np = None
try:
    from PIL import Image
except ImportError:  # pragma: no cover
    Image = None


class Names(unittest.TestCase):
    def test_python_names(self):
        self.assertEqual(python_name("shot.acquire"), "shot_acquire")
        self.assertEqual(python_name("rpc.discover"), "rpc_discover")
        self.assertEqual(python_name("lock.force_release"), "lock_force_release")
        self.assertEqual(python_name("sim.injectFault"), "sim_inject_fault")
        self.assertEqual(python_name("import"), "import_")
        self.assertEqual(param_api_name("lambda_"), "lambda")
        self.assertEqual(param_api_name("delay_fs"), "delay_fs")


class ErrorClasses(unittest.TestCase):
    def test_every_code_of_core_has_its_class(self):
        # The list the daemon answers with (core/include/cup/core/error.h), read independently.
        with open(os.path.join(SOURCE_DIR, "core", "include", "cup", "core", "error.h")) as f:
            codes = {int(c) for c in re.findall(r"k\w+ = (-32\d{3}),", f.read())}
        self.assertGreaterEqual(len(codes), 15)
        self.assertEqual(codes, set(errors.ERROR_CLASSES))
        for code in codes:
            e = errors.error_from_response({"code": code, "message": "m", "data": {"field": "x"}}, "a.b")
            self.assertIs(type(e), errors.ERROR_CLASSES[code])
            self.assertEqual((e.code, e.message, e.data, e.method), (code, "m", {"field": "x"}, "a.b"))
            self.assertIsInstance(e, cupd_client.CupdError)

    def test_unknown_code_is_the_base_class(self):
        e = errors.error_from_response({"code": -31999, "message": "new"})
        self.assertIs(type(e), cupd_client.CupdError)
        self.assertEqual(e.code, -31999)

    def test_api_names(self):
        self.assertEqual(cupd_client.Busy.name, "busy")
        self.assertIs(cupd_client.DeviceError, cupd_client.DeviceFault)
        self.assertTrue(issubclass(cupd_client.InvalidParams, ValueError))
        self.assertFalse(issubclass(cupd_client.CallTimeout, cupd_client.CupdError))


@unittest.skipIf(np is None, "numpy is the second implementation of .npy")
class Npy(unittest.TestCase):
    def test_plain_decoder_matches_numpy(self):
        rng = np.random.default_rng(7)
        cases = [rng.integers(0, 65535, (5, 7)).astype("<u2"), rng.integers(0, 2, (3, 4)).astype("u1"),
                 rng.standard_normal((2, 3, 4)).astype("<f4"), rng.standard_normal(6).astype(">f8"),
                 rng.integers(-9, 9, (4, 1)).astype("<i8"), np.zeros((0, 3), "<f4")]
        for a in cases:
            buffer = io.BytesIO()
            np.save(buffer, a)
            plain = arrays._decode_npy_plain(buffer.getvalue())
            self.assertEqual(plain.shape, a.shape)
            self.assertEqual(plain.dtype, a.dtype.name)
            self.assertEqual(plain.tolist(), a.tolist())
            if a.size:
                self.assertEqual(plain[(a.ndim - 1) * (1,) + (-1,)], a[(a.ndim - 1) * (1,) + (-1,)])
            np.testing.assert_array_equal(arrays.decode_npy(buffer.getvalue()), a)

    def test_rejects_what_it_cannot_read(self):
        with self.assertRaisesRegex(ValueError, "magic"):
            arrays._decode_npy_plain(b"not npy")
        buffer = io.BytesIO()
        np.save(buffer, np.zeros(4, "<u2"))
        with self.assertRaisesRegex(ValueError, "needs 8"):
            arrays._decode_npy_plain(buffer.getvalue()[:-2])

    def test_a_header_bigger_than_its_data_is_refused_before_allocating(self):
        # 20 bytes that declare 4 GiB: numpy would reserve it all before finding the data short.
        for shape in ((4 << 30,), (1 << 40,), (1 << 20, 1 << 20, 1 << 20)):
            header = ("{'descr': '|u1', 'fortran_order': False, 'shape': %r, }" % (shape,)).encode().ljust(117) + b"\n"
            data = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + b"0123456789"
            for decode in (arrays.decode_npy, arrays._decode_npy_plain):
                tracemalloc.start()
                try:
                    with self.assertRaisesRegex(ValueError, "holds 10 bytes"):
                        decode(data)
                    peak = tracemalloc.get_traced_memory()[1]
                finally:
                    tracemalloc.stop()
                self.assertLess(peak, 1 << 20, (shape, decode))


def _png(width, height, colour, depth, rows, filters):
    """A PNG written here with the given row filters (PNG spec §9), to reach every unfilter."""
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
    bpp = channels * depth // 8
    raw, prev = bytearray(), bytearray(width * bpp)
    for y, row in enumerate(rows):
        line = bytearray()
        for v in row:
            line += struct.pack(">H", v) if depth == 16 else bytes([v])
        kind = filters[y % len(filters)]
        out = bytearray(len(line))
        for i in range(len(line)):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], (prev[i - bpp] if i >= bpp else 0)
            if kind == 0:
                pred = 0
            elif kind == 1:
                pred = a
            elif kind == 2:
                pred = b
            elif kind == 3:
                pred = (a + b) >> 1
            else:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            out[i] = (line[i] - pred) & 0xFF
        raw += bytes([kind]) + out
        prev = line

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(bytes(raw))) + chunk(b"IEND", b""))


class Png(unittest.TestCase):
    def test_every_filter_and_layout_round_trips(self):
        import random
        rnd = random.Random(3)
        for colour, depth in [(0, 8), (0, 16), (2, 8), (4, 8), (6, 16)]:
            channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
            width, height = 9, 10
            top = 65535 if depth == 16 else 255
            rows = [[rnd.randint(0, top) for _ in range(width * channels)] for _ in range(height)]
            image = arrays.decode_png(_png(width, height, colour, depth, rows, [0, 1, 2, 3, 4]))
            self.assertEqual((image.width, image.height, image.channels, image.bit_depth),
                             (width, height, channels, depth))
            self.assertEqual(list(image.values), [v for row in rows for v in row])

    @unittest.skipIf(Image is None or np is None, "Pillow is the second implementation of PNG")
    def test_matches_pillow(self):
        rng = np.random.default_rng(5)
        for mode, a in [("L", rng.integers(0, 255, (31, 17)).astype(np.uint8)),
                        ("I;16", rng.integers(0, 65535, (13, 29)).astype(np.uint16)),
                        ("RGB", rng.integers(0, 255, (12, 11, 3)).astype(np.uint8))]:
            buffer = io.BytesIO()
            Image.fromarray(a, mode=mode).save(buffer, format="PNG")
            np.testing.assert_array_equal(arrays.decode_png(buffer.getvalue()).to_numpy(), a)

    def test_bad_crc_is_an_error(self):
        data = bytearray(_png(2, 2, 0, 8, [[1, 2], [3, 4]], [0]))
        data[20] ^= 0xFF  # inside IHDR
        with self.assertRaisesRegex(ValueError, "CRC"):
            arrays.decode_png(bytes(data))

    def test_data_that_inflates_beyond_the_header_is_refused(self):
        def chunk(kind, body):
            return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
        bomb = zlib.compress(bytes(64 << 20), 9)  # 64 MiB of zeros in 64 KiB
        for width, height, colour, depth in [(2, 2, 0, 8), (256, 256, 6, 16)]:
            data = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0))
                    + chunk(b"IDAT", bomb) + chunk(b"IEND", b""))
            tracemalloc.start()
            try:
                with self.assertRaisesRegex(ValueError, "inflates beyond"):
                    arrays.decode_png(data)
                peak = tracemalloc.get_traced_memory()[1]
            finally:
                tracemalloc.stop()
            self.assertLess(peak, 8 << 20, (width, height))

    def test_a_header_beyond_the_limit_is_refused_before_inflating(self):
        def chunk(kind, body):
            return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
        data = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1 << 20, 1 << 20, 16, 6, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(bytes(16 << 20))) + chunk(b"IEND", b""))
        tracemalloc.start()
        try:
            with self.assertRaisesRegex(ValueError, "limit"):
                arrays.decode_png(data)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        self.assertLess(peak, 4 << 20)
        small = _png(3, 2, 0, 8, [[1, 2, 3], [4, 5, 6]], [0])
        with self.assertRaisesRegex(ValueError, "limit"):
            arrays.decode_png(small, limit=5)  # 2 rows of 1 + 3 bytes
        self.assertEqual(list(arrays.decode_png(small, limit=8).values), [1, 2, 3, 4, 5, 6])


class OptionalPackages(unittest.TestCase):
    """Without h5py or matplotlib the helpers say what to install (None in sys.modules makes an
    import fail as if the package were missing)."""

    def test_open_shot_file_without_h5py(self):
        from unittest import mock
        with mock.patch.dict(sys.modules, {"h5py": None}):
            with self.assertRaisesRegex(ImportError, "python3-h5py.*shot_array"):
                cupd_client.open_shot_file({"file": __file__})

    def test_example_plot_without_matplotlib(self):
        import importlib.util
        from unittest import mock
        path = os.path.join(SOURCE_DIR, "clients", "python", "examples", "sweep_time_zero.py")
        spec = importlib.util.spec_from_file_location("sweep_time_zero", path)
        example = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(example)
        with mock.patch.dict(sys.modules, {"matplotlib": None, "matplotlib.pyplot": None}):
            with self.assertRaises(SystemExit) as caught:
                example.plot(os.devnull, {"points": []})
        self.assertIn("matplotlib is not installed", str(caught.exception.code))

    def test_array_without_numpy(self):
        header = b"{'descr': '<u2', 'fortran_order': False, 'shape': (2, 3), }".ljust(117) + b"\n"  # .npy 1.0 by hand
        data = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + struct.pack("<6H", 1, 2, 3, 4, 5, 65535)
        a = arrays._decode_npy_plain(data)
        self.assertEqual((a.shape, a.dtype, a.tolist(), a[1, 2]), ((2, 3), "uint16", [[1, 2, 3], [4, 5, 65535]], 65535))


class ScriptedServer:
    """A loopback server that answers from a script: it reads requests and hands each to
    ``handler(conn, request)``, which writes whatever lines it likes."""

    DISCOVER = {"openrpc": "1.2.6", "methods": [
        {"name": "rpc.discover", "params": []},
        {"name": "echo.slow", "params": [{"name": "value", "required": True, "schema": {}}]},
        {"name": "echo.now", "params": [{"name": "value", "required": True, "schema": {}}]},
        {"name": "shot.acquire", "params": [{"name": "lambda", "schema": {"type": "number"}}]},
        {"name": "events.subscribe", "params": [{"name": "topics", "required": True}]},
        {"name": "events.unsubscribe", "params": [{"name": "topics", "required": True}]},
    ]}

    def __init__(self, handler, discover=None):
        self.handler = handler
        self.discover = self.DISCOVER if discover is None else discover
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self.requests = []
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        conn, _ = self.listener.accept()
        self.listener.close()
        with conn:
            for line in conn.makefile("rb"):
                request = json.loads(line)
                self.requests.append(request)
                if request["method"] == "rpc.discover":
                    self.send(conn, {"jsonrpc": "2.0", "id": request["id"], "result": self.discover})
                elif self.handler(conn, request) == "close":
                    return

    @staticmethod
    def send(conn, message):
        conn.sendall(json.dumps(message).encode() + b"\n")


class Routing(unittest.TestCase):
    def test_replies_out_of_order_and_events_between(self):
        held = []

        def handler(conn, request):
            reply = {"jsonrpc": "2.0", "id": request["id"], "result": request["params"]}
            if request["method"] == "echo.slow":
                held.append(reply)  # answered after the next one
                return None
            if request["method"] == "events.subscribe":
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"],
                                           "result": {"topics": request["params"]["topics"], "snapshot": {"state": "idle"}}})
                return None
            ScriptedServer.send(conn, {"jsonrpc": "2.0", "method": "event",
                                       "params": {"topic": "t", "seq": 1, "time": "now", "data": {"k": 1}}})
            ScriptedServer.send(conn, {"jsonrpc": "2.0", "method": "event",
                                       "params": {"topic": "other", "seq": 1, "time": "now", "data": {}}})
            ScriptedServer.send(conn, reply)
            for r in held:
                ScriptedServer.send(conn, r)
            held.clear()
            return None

        server = ScriptedServer(handler)
        with cupd_client.Client("127.0.0.1", server.port, timeout=10) as client:
            self.assertEqual(set(client.methods), {"rpc_discover", "echo_slow", "echo_now", "shot_acquire",
                                                   "events_subscribe", "events_unsubscribe"})
            stream = client.events(["t"])
            self.assertEqual(stream.snapshot, {"state": "idle"})
            results = {}
            slow = threading.Thread(target=lambda: results.setdefault("slow", client.echo_slow("a")))
            slow.start()
            while not held:  # the slow request has reached the server
                threading.Event().wait(0.01)
            self.assertEqual(client.echo_now(value="b"), {"value": "b"})
            slow.join(10)
            self.assertEqual(results["slow"], {"value": "a"})
            event = stream.next(5)
            self.assertEqual((event.topic, event.seq, event.data), ("t", 1, {"k": 1}))
            self.assertIsNone(stream.next(0.05))  # "other" was not asked for
            stream.close()
        # positional args by rpc.discover's order; lambda_ goes out as lambda
        sent = {r["method"]: r.get("params") for r in server.requests}
        self.assertEqual(sent["echo.slow"], {"value": "a"})
        self.assertEqual(sent["events.unsubscribe"], {"topics": ["t"]})

    def test_keyword_param_and_lost_connection(self):
        def handler(conn, request):
            return "close"  # no answer: the connection ends with the call pending

        server = ScriptedServer(handler)
        client = cupd_client.Client("127.0.0.1", server.port, timeout=10)
        with self.assertRaises(cupd_client.ConnectionLost):
            client.shot_acquire(lambda_=0.5)
        self.assertEqual(server.requests[-1]["params"], {"lambda": 0.5})
        with self.assertRaises(cupd_client.ConnectionLost):
            client.echo_now(value=1)
        client.close()

    def test_call_timeout_then_the_connection_still_works(self):
        def handler(conn, request):
            if request["method"] == "echo.now":
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"], "result": request["params"]})
            elif request["method"] == "echo.slow":
                return None  # never answered
            return None

        server = ScriptedServer(handler)
        with cupd_client.Client("127.0.0.1", server.port, timeout=10) as client:
            with self.assertRaises(cupd_client.CallTimeout):
                client.echo_slow(value=1, _timeout=0.2)
            self.assertEqual(client.echo_now(value=2), {"value": 2})
            with self.assertRaises(TypeError):
                client.echo_now(1, 2)

    def test_error_reply_becomes_its_class(self):
        def handler(conn, request):
            ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"], "error": {
                "code": -32003, "message": "a job holds the devices", "data": {"job_id": "j-1"}}})

        server = ScriptedServer(handler)
        with cupd_client.Client("127.0.0.1", server.port, timeout=10) as client:
            with self.assertRaises(cupd_client.Busy) as caught:
                client.echo_now(value=1)
            self.assertEqual(caught.exception.job_id, "j-1")
            self.assertIn("echo.now", str(caught.exception))

    def test_no_daemon_is_a_transport_error(self):
        listener = socket.create_server(("127.0.0.1", 0))
        port = listener.getsockname()[1]
        listener.close()
        with self.assertRaisesRegex(cupd_client.TransportError, "cannot connect"):
            cupd_client.Client("127.0.0.1", port, connect_timeout=2)


class BrokenServer(unittest.TestCase):
    """What a broken or hostile server sends must not take the client apart."""

    def test_methods_named_like_the_clients_own_attributes_are_skipped(self):
        def handler(conn, request):
            ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"], "result": {"called": request["method"]}})

        own = ["close", "call", "_conn", "_sock", "timeout", "methods", "method_specs", "role", "events",
               "__init__", "__class__", "_generate_methods", "Close"]
        discover = {"methods": [{"name": "rpc.discover", "params": []}, {"name": "echo.now", "params": []}]
                    + [{"name": name, "params": []} for name in own]
                    + [5, {"name": 7}, {"params": []}, {"name": "bad.params", "params": "x"},
                       {"name": "bad.param", "params": [{"nom": "x"}]}, {"name": "echo.now", "params": []},
                       {"name": "", "params": []}, {"name": "odd.schema", "params": [{"name": "x", "schema": 3}]},
                       {"name": "dash.param", "params": [{"name": "delay-fs"}]}]}
        server = ScriptedServer(handler, discover)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            client = cupd_client.Client("127.0.0.1", server.port, timeout=10)
        try:
            said = "\n".join(str(w.message) for w in caught)
            for name in ["close", "call", "_conn", "_sock", "timeout", "methods", "events", "__init__", "7", "bad.params"]:
                self.assertIn(repr(name) if name != "7" else "7", said)
            self.assertTrue(all(issubclass(w.category, RuntimeWarning) for w in caught))
            # The client's own attributes are its own.
            self.assertEqual(client.close.__func__, cupd_client.Client.close)
            self.assertEqual(client.call.__func__, cupd_client.Client.call)
            self.assertEqual(client.timeout, 10)
            self.assertIsInstance(client.methods, dict)
            self.assertIsNone(client.role)
            self.assertEqual(set(client.methods), {"rpc_discover", "echo_now", "odd_schema", "dash_param"})
            self.assertEqual(client.echo_now(), {"called": "echo.now"})
            self.assertIn("odd.schema", client.odd_schema.__doc__)
            # The skipped ones are still reachable by their API names.
            self.assertEqual(client.call("close"), {"called": "close"})
            self.assertIn("close", client.method_specs)
        finally:
            client.close()
        self.assertTrue(client.closed)

    def test_a_discover_document_that_is_no_object_gives_no_methods(self):
        def handler(conn, request):
            ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"], "result": {}})

        for document in ([1, 2], "x", {"methods": 5}):
            server = ScriptedServer(handler, document)
            with warnings.catch_warnings(record=True):
                warnings.simplefilter("always")
                with cupd_client.Client("127.0.0.1", server.port, timeout=10) as client:
                    self.assertEqual(client.methods, {})
                    self.assertEqual(client.call("echo.now"), {})

    def test_one_bad_event_does_not_drop_the_connection(self):
        def event(params):
            return json.dumps({"jsonrpc": "2.0", "method": "event", "params": params}).encode() + b"\n"

        def handler(conn, request):
            if request["method"] == "events.subscribe":
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"], "result": {"topics": ["t"]}})
                conn.sendall(b"not json at all\n"
                             + b'{"jsonrpc":"2.0","method":"event","params":{"topic":"t\xff"}}\n'  # not UTF-8
                             + b"[" * 100000 + b"]" * 100000 + b"\n"  # deeper than Python's parser goes
                             + event(5) + event([1, 2]) + event(None) + b"[1, 2]\n" + b'"text"\n'
                             + event({"topic": "t", "seq": "abc", "time": 1, "data": [1]})
                             + event({"topic": "t", "seq": 2, "time": "now", "data": {"k": 1}}))
            else:
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"], "result": request["params"]})

        server = ScriptedServer(handler)
        with self.assertLogs("cupd_client", level="WARNING") as logged:
            with cupd_client.Client("127.0.0.1", server.port, timeout=10) as client:
                stream = client.events(["t"])
                first = stream.next(5)
                self.assertIsNotNone(first)
                self.assertEqual((first.topic, first.seq, first.data), ("t", -1, {"value": [1]}))
                second = stream.next(5)
                self.assertEqual((second.topic, second.seq, second.data), ("t", 2, {"k": 1}))
                self.assertFalse(client.closed)
                self.assertEqual(client.echo_now(value=3), {"value": 3})
                self.assertEqual(client.skipped_messages, 8)
        self.assertTrue(any("not JSON" in line for line in logged.output), logged.output)

    def test_a_listener_that_fails_does_not_stop_the_others(self):
        def handler(conn, request):
            if request["method"] == "events.subscribe":
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"], "result": {}})
                for seq in (1, 2):
                    ScriptedServer.send(conn, {"jsonrpc": "2.0", "method": "event",
                                               "params": {"topic": "t", "seq": seq, "time": "", "data": {}}})
            else:
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": request["id"], "result": {}})

        server = ScriptedServer(handler)
        with cupd_client.Client("127.0.0.1", server.port, timeout=10) as client:
            def broken(params):
                if params is not None:
                    raise RuntimeError("a listener's bug")
            client._conn.add_listener(broken)
            with self.assertLogs("cupd_client", level="WARNING"):
                stream = client.events(["t"])
                self.assertEqual([stream.next(5).seq, stream.next(5).seq], [1, 2])
            self.assertFalse(client.closed)
            self.assertEqual(client.echo_now(value=1), {})

    def test_silence_after_garbage_says_what_came(self):
        def handler(conn, request):
            conn.sendall(b"garbage\n")  # and never the answer

        server = ScriptedServer(handler)
        with cupd_client.Client("127.0.0.1", server.port, timeout=10) as client:
            with self.assertLogs("cupd_client", level="WARNING"):
                with self.assertRaisesRegex(cupd_client.CallTimeout, "1 line.* could not read .*not JSON"):
                    client.echo_now(value=1, _timeout=0.3)


class SweepWaiting(unittest.TestCase):
    """Client.sweep() against a scripted daemon that sends sweep events as cupd does
    (sweep.point: {sweep_id, index, done_points, total_points, point, fit}; sweep.state:
    {sweep_id, state, ...}) and answers sweep.get with the record."""

    def run_sweep(self, script, final_state, **kwargs):
        points = [{"index": k, "delay_fs": d, "omega_deg_per_ps": d * 0.04, "status": "ok"}
                  for k, d in enumerate([-20.0, 0.0, 20.0])]

        def event(topic, data):
            return {"jsonrpc": "2.0", "method": "event", "params": {"topic": topic, "seq": 0, "time": "t", "data": data}}

        def handler(conn, request):
            method, rid = request["method"], request["id"]
            if method == "events.subscribe":
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": rid, "result": {"topics": [], "snapshot": {}}})
            elif method == "sweep.start":
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": rid, "result": {"sweep_id": "s1"}})
                for kind, arg in script:
                    if kind == "point":
                        ScriptedServer.send(conn, event("sweep.point", {"sweep_id": "s1", "index": arg, "done_points": arg + 1,
                                                                        "total_points": 3, "point": points[arg]}))
                    else:
                        ScriptedServer.send(conn, event("sweep.state", {"sweep_id": "s1", "state": arg}))
            elif method == "sweep.get":
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": rid, "result": {
                    "sweep_id": "s1", "state": final_state, "done_points": 3, "total_points": 3, "points": points}})
            else:
                ScriptedServer.send(conn, {"jsonrpc": "2.0", "id": rid, "result": {}})

        server = ScriptedServer(handler)
        seen = []
        with cupd_client.Client("127.0.0.1", server.port, timeout=10) as client:
            try:
                return client.sweep(lambda p: seen.append(p.get("point", p)["index"]), start_fs=-20, stop_fs=20,
                                    step_fs=20, poll_s=0.5, timeout=30, **kwargs), seen, server
            except cupd_client.SweepFailed as e:
                return e, seen, server

    def test_a_lost_point_event_still_reaches_progress(self):
        result, seen, server = self.run_sweep([("point", 0), ("point", 2), ("state", "done")], "done")
        self.assertEqual(result["state"], "done")
        self.assertEqual(seen, [0, 2, 1])  # 1 from sweep.get, after the events
        start = [r for r in server.requests if r["method"] == "sweep.start"][0]
        self.assertEqual(start["params"], {"start_fs": -20, "stop_fs": 20, "step_fs": 20})

    def test_a_pause_is_waited_out(self):
        result, seen, server = self.run_sweep([("point", 0), ("state", "paused"), ("state", "running"),
                                               ("point", 1), ("point", 2), ("state", "done")], "done")
        self.assertEqual(seen, [0, 1, 2])
        self.assertEqual(result["state"], "done")

    def test_a_failed_sweep_raises_with_its_result(self):
        result, seen, server = self.run_sweep([("point", 0), ("state", "failed")], "failed")
        self.assertIsInstance(result, cupd_client.SweepFailed)
        self.assertEqual(result.result["state"], "failed")
        self.assertIn("ended failed", str(result))

    def test_silence_is_resolved_by_asking(self):
        # no events at all: the poll (sweep.get) finds the sweep done
        result, seen, server = self.run_sweep([], "done")
        self.assertEqual(seen, [0, 1, 2])
        self.assertIn("sweep.get", [r["method"] for r in server.requests])


if __name__ == "__main__":
    unittest.main()
