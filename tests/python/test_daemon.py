"""The Python client against the real cupd on the simulated lab: the method set against
rpc.discover, error codes as exception classes with their data, pipelined calls from two
threads, the event iterator around a shot, the shot summary, the HDF5 and shot.data helpers,
auth.login with a token file, and the Unix socket."""

import importlib.util
import inspect
import json
import math
import os
import shutil
import socket
import tempfile
import threading
import unittest

import cupd_client
from cupd_process import DaemonTestCase

TOKEN = "py-client-token-0123456789abcdef"
SHOT = {"iterations": 5}  # few iterations: these tests look at the plumbing, not the physics


def raw_call(port, method, params=None):
    """One call over a bare socket, without cupd_client: the independent view of the daemon."""
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": params or {}}).encode() + b"\n")
        f = s.makefile("rb")
        while True:
            message = json.loads(f.readline())
            if message.get("id") == 1:
                return message["result"]


def theory_omega_deg_per_ps(l1, l2, delay_fs, tau_ps, tau0_fs):
    """PHYSICS.md: C = (4 ln 2 / τ²)·sqrt(τ²/τ0² − 1) (eq. 5), Ω = C·δt/(l1 − l2)."""
    tau0_ps = tau0_fs * 1e-3
    chirp = 4 * math.log(2) / tau_ps ** 2 * math.sqrt(tau_ps ** 2 / tau0_ps ** 2 - 1)
    return math.degrees(chirp * delay_fs * 1e-3 / (l1 - l2))


class Daemon(DaemonTestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="cupd-pyclient-")
        cls.token_file = os.path.join(cls.dir, "token")
        with open(cls.token_file, "w") as f:
            f.write(TOKEN + "\n")
        os.chmod(cls.token_file, 0o600)
        cls.unix_path = os.path.join(cls.dir, "cupd.sock")
        # Only 127.0.0.1 is trusted, so a client from 127.0.0.9 is an observer until it logs in.
        cls.overrides = {"access": {"trusted": ["127.0.0.1/32"], "token_file": cls.token_file},
                         "unix_socket": cls.unix_path}
        try:
            super().setUpClass()
        except BaseException:  # tearDownClass does not run after a failed or skipped setUpClass
            shutil.rmtree(cls.dir, ignore_errors=True)
            raise
        cls.client = cupd_client.Client("127.0.0.1", cls.daemon.port, timeout=120)

    @classmethod
    def tearDownClass(cls):
        cls.client.close()
        super().tearDownClass()
        shutil.rmtree(cls.dir, ignore_errors=True)

    def connect(self, **kwargs):
        return cupd_client.Client("127.0.0.1", self.daemon.port, timeout=120, **kwargs)

    # --- the method set ------------------------------------------------------------------------

    def test_every_method_of_rpc_discover_is_a_python_method(self):
        discovered = {m["name"] for m in raw_call(self.daemon.port, "rpc.discover")["methods"]}
        self.assertIn("shot.acquire", discovered)
        self.assertEqual(set(self.client.methods.values()), discovered)
        self.assertEqual({m["name"] for m in raw_call(self.daemon.port, "system.methods")}, discovered)
        for api in discovered:
            py = api.replace(".", "_")
            self.assertEqual(self.client.methods[py], api)
            self.assertTrue(callable(getattr(self.client, py)), py)
        self.assertEqual(self.client.system_info()["name"], raw_call(self.daemon.port, "system.info")["name"])
        self.assertIn("delay_fs", str(inspect.signature(self.client.shot_acquire)))
        self.assertIn("lambda_", str(inspect.signature(self.client.shot_acquire)))

    # --- errors --------------------------------------------------------------------------------

    def test_error_codes_become_exception_classes_with_data(self):
        with self.assertRaises(cupd_client.MethodNotFound) as e:
            self.client.call("no.such_method")
        self.assertEqual(e.exception.code, -32601)
        with self.assertRaises(cupd_client.InvalidParams) as e:
            self.client.shot_acquire(iterations=-3)
        self.assertEqual(e.exception.code, -32602)
        self.assertEqual(e.exception.field, "iterations")
        self.assertIn("expected", e.exception.data)
        with self.assertRaises(cupd_client.InvalidParams) as e:
            self.client.stage_move(delay_fs="far")
        self.assertEqual(e.exception.data.get("field"), "delay_fs")
        with self.assertRaises(cupd_client.NotFound) as e:
            self.client.shot_get(shot_id="20000101-000000-0000")
        self.assertEqual(e.exception.code, -32004)

    def test_unauthorized_then_login_with_the_token_file(self):
        with cupd_client.Client("127.0.0.1", self.daemon.port, source_address="127.0.0.9") as outsider:
            self.assertIn("name", outsider.system_info())  # observers may read
            with self.assertRaises(cupd_client.Unauthorized) as e:
                outsider.lock_acquire(owner="outsider")
            self.assertEqual(e.exception.code, -32005)
            self.assertIn("auth.login", e.exception.message)
        empty = os.path.join(self.dir, "empty")
        open(empty, "w").close()
        with self.assertRaisesRegex(ValueError, "empty"):
            cupd_client.Client("127.0.0.1", self.daemon.port, token_file=empty)
        with cupd_client.Client("127.0.0.1", self.daemon.port, source_address="127.0.0.10",
                                token_file=self.token_file) as insider:
            self.assertEqual(insider.role, "operator")
            insider.lock_acquire(owner="py-test")
            insider.lock_release()
        self.assertNotIn(TOKEN, self.daemon.output())

    def test_locked_and_busy(self):
        with self.connect() as other:
            other.lock_acquire(owner="someone else")
            try:
                with self.assertRaises(cupd_client.Locked) as e:
                    self.client.lock_acquire(owner="me")
                self.assertEqual(e.exception.code, -32050)
                self.assertIn("someone else", e.exception.message)
            finally:
                other.lock_release()
        started = self.client.shot_acquire(wait=False, iterations=200, save=False)
        try:
            with self.assertRaises(cupd_client.Busy) as e:
                self.client.shot_acquire(**SHOT)
            self.assertEqual(e.exception.job_id, started["job_id"])
        finally:
            self.client.jobs_cancel(job_id=started["job_id"])
            self.wait_idle()

    def wait_idle(self):
        with self.client.events(["shot.done", "shot.failed"]) as stream:
            while self.client.system_status()["job"] is not None:
                stream.next(5)  # woken by the job's end, re-checked in any case

    # --- threads -------------------------------------------------------------------------------

    def test_pipelined_calls_from_two_threads(self):
        source = self.client.source_get()
        results, failures = {}, []

        def worker(sign):
            try:
                for k in range(40):
                    delay = sign * (k + 1) * 2.5
                    r = self.client.model_theory(l1=source["l1"], l2=source["l2"], delay_fs=delay,
                                                 tau_ps=40, tau0_fs=48)
                    results[delay] = r["omega_deg_per_ps"]
                    if k % 10 == 0:
                        self.client.system_status()
            except Exception as e:  # reported below, on the test's thread
                failures.append(e)

        threads = [threading.Thread(target=worker, args=(s,)) for s in (1, -1)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        self.assertEqual(failures, [])
        self.assertEqual(len(results), 80)
        for delay, omega in results.items():
            expected = theory_omega_deg_per_ps(source["l1"], source["l2"], delay, 40, 48)
            self.assertAlmostEqual(omega, expected, delta=1e-6 * abs(expected), msg=f"δt {delay}")

    # --- shots, events, files ------------------------------------------------------------------

    @classmethod
    def the_shot(cls):
        """One shot for the tests that look at a shot, taken while the events are watched."""
        if not hasattr(cls, "_shot"):
            with cls.client.events(["shot.started", "shot.done"]) as stream:
                cls._shot = cls.client.shot(delay_fs=30, label="py-client", **SHOT)
                cls._events = []
                while not any(e.topic == "shot.done" for e in cls._events):
                    event = stream.next(30)
                    if event is None:
                        break
                    cls._events.append(event)
        return cls._shot, cls._events

    def test_event_iterator_sees_the_shot_start_and_end(self):
        shot, events = self.the_shot()
        topics = [e.topic for e in events]
        self.assertIn("shot.started", topics)
        self.assertIn("shot.done", topics)
        self.assertLess(topics.index("shot.started"), topics.index("shot.done"))
        done = events[topics.index("shot.done")]
        self.assertEqual(done.data.get("shot_id"), shot["shot_id"])
        self.assertTrue(done.time)

    def test_shot_summary_fields(self):
        shot, _ = self.the_shot()
        for key in ("shot_id", "time", "label", "delay_fs", "stage_position_um", "source", "raw",
                    "reconstruction", "analysis", "file", "timings_ms"):
            self.assertIn(key, shot)
        self.assertEqual(shot["label"], "py-client")
        self.assertAlmostEqual(shot["delay_fs"], 30, delta=0.5)
        self.assertEqual(shot["reconstruction"]["iterations"], SHOT["iterations"])
        b, h, w = shot["reconstruction"]["shape"]
        rows, cols = shot["raw"]["shape"]
        self.assertEqual(cols, w)
        self.assertEqual(rows, h + b - 1)  # the streak shears each frame by a row (README)
        a = shot["analysis"]
        theory = theory_omega_deg_per_ps(shot["source"]["l1"], shot["source"]["l2"], shot["delay_fs"],
                                         shot["source"]["tau_ps"], shot["source"]["tau0_fs"])
        self.assertAlmostEqual(a["theory_omega_deg_per_ps"], theory, delta=1e-6 * abs(theory))
        self.assertAlmostEqual(a["relative_error"], (a["omega_deg_per_ps"] - theory) / theory, delta=1e-6)
        self.assertEqual(self.client.shot_get(shot["shot_id"])["shot_id"], shot["shot_id"])

    def test_h5_helper_reads_raw_back(self):
        if not (importlib.util.find_spec("h5py") and importlib.util.find_spec("numpy")):
            self.skipTest("h5py and numpy are not installed")
        import numpy as np
        shot, _ = self.the_shot()
        with self.client.open_shot_file(shot) as f:
            raw = f["raw"][()]
            self.assertEqual(json.loads(f.attrs["summary"])["shot_id"], shot["shot_id"])
        self.assertEqual(list(raw.shape), shot["raw"]["shape"])
        self.assertEqual(raw.dtype, np.uint16)
        self.assertEqual(int(raw.max()), shot["raw"]["max"])
        self.assertAlmostEqual(float(raw.mean()), shot["raw"]["mean"], delta=1e-6 * max(1.0, shot["raw"]["mean"]))
        # the same frame over the socket, as .npy and as 16-bit PNG
        np.testing.assert_array_equal(self.client.shot_array(shot["shot_id"], "raw"), raw)
        png = self.client.shot_array(shot["shot_id"], "raw", format="png")
        self.assertEqual((png.height, png.width, png.bit_depth), raw.shape + (16,))
        np.testing.assert_array_equal(png.to_numpy(), raw)
        with self.client.open_shot_file(shot["shot_id"]) as f:  # by id, through shot.get
            self.assertEqual(f["cube"].shape, tuple(shot["reconstruction"]["shape"]))
        with self.assertRaisesRegex(FileNotFoundError, "shot_array"):
            cupd_client.open_shot_file({"shot_id": "x", "file": os.path.join(self.dir, "gone.h5")})

    # --- the Unix socket -----------------------------------------------------------------------

    def test_unix_socket(self):
        with cupd_client.Client(unix=self.unix_path) as local:
            self.assertEqual(local.system_info()["data_dir"], self.client.system_info()["data_dir"])
            self.assertEqual(set(local.methods), set(self.client.methods))


if __name__ == "__main__":
    unittest.main()
