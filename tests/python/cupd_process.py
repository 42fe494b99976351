"""A real cupd for the Python client's tests: the simulated lab in-process, a temporary data
dir and config, a free loopback port (cupd binds port 0 and prints the one it got), stopped
with SIGTERM at the end (SIGKILL past its deadline). The Python twin of
tests/support/daemon_process.h.

CTest runs each test file through tests/support/netns_run.sh: the simulated camera's GVCP port
3956 is fixed, so each daemon needs a network namespace of its own. Where none can be made
the wrapper says why in CUP_NETNS_UNAVAILABLE and the tests skip with that message.
"""

import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import unittest

SOURCE_DIR = os.environ.get("CUP_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
CUPD = os.environ.get("CUPD", os.path.join(SOURCE_DIR, "build", "bin", "cupd"))
_LISTENING = re.compile(r"cupd listening on ([0-9.]+):([0-9]+)")


def merge_patch(target, patch):
    """RFC 7386, as DaemonProcess merges its overrides."""
    if not isinstance(patch, dict):
        return patch
    result = dict(target) if isinstance(target, dict) else {}
    for key, value in patch.items():
        if value is None:
            result.pop(key, None)
        else:
            result[key] = merge_patch(result.get(key), value)
    return result


def skip_reason():
    why = os.environ.get("CUP_NETNS_UNAVAILABLE")
    if why:
        return "the simulated lab's camera needs a network namespace of its own: " + why
    if not os.access(CUPD, os.X_OK):
        return f"cupd is not built at {CUPD} (set CUPD)"
    return None


class CupdProcess:
    def __init__(self, overrides=None, calibrate=False):
        with open(os.path.join(SOURCE_DIR, "config", "sim.json")) as f:
            config = json.load(f)
        config["sim"]["calibrate_at_start"] = calibrate  # a calibration takes seconds
        self.config = merge_patch(config, overrides or {})
        self.work_dir = tempfile.mkdtemp(prefix="cupd-pytest-")
        self.data_dir = os.path.join(self.work_dir, "data")
        self.config["listen"] = "127.0.0.1:0"
        self.config["data_dir"] = self.data_dir
        self.config_path = os.path.join(self.work_dir, "config.json")
        with open(self.config_path, "w") as f:
            json.dump(self.config, f, indent=2)
        self.port = None
        self.process = None
        self._output = []
        self._output_lock = threading.Lock()
        self._listening = threading.Event()

    def start(self, timeout=60.0, extra_args=()):
        self.process = subprocess.Popen([CUPD, "--config", self.config_path, *extra_args], cwd=self.work_dir,
                                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self._reader = threading.Thread(target=self._read_output, daemon=True)
        self._reader.start()
        if not self._listening.wait(timeout) or self.port is None:
            try:  # the output ended: cupd is exiting, or has exited
                code = self.process.wait(5.0)
            except subprocess.TimeoutExpired:
                code = None
            self.stop()
            why = f"exited with status {code}" if code is not None else f"did not report listening within {timeout} s"
            raise RuntimeError(f"cupd ({CUPD}) {why}:\n{self.output()}")
        return self

    def _read_output(self):
        for raw in self.process.stdout:
            line = raw.decode(errors="replace")
            with self._output_lock:
                self._output.append(line)
            m = _LISTENING.search(line)
            if m and self.port is None:
                self.port = int(m.group(2))
                self._listening.set()
        self._listening.set()  # exited: start() stops waiting

    def output(self):
        with self._output_lock:
            return "".join(self._output)

    def stop(self, timeout=15.0):
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        code = self.process.returncode if self.process is not None else None
        if self.process is not None and self.process.stdout is not None:
            self._reader.join(5.0)  # it reads to the end of what cupd wrote
            self.process.stdout.close()
        shutil.rmtree(self.work_dir, ignore_errors=True)
        return code


class DaemonTestCase(unittest.TestCase):
    """One cupd for the whole class (setUpClass), with ``overrides`` over config/sim.json."""

    overrides = {}
    calibrate = False

    @classmethod
    def setUpClass(cls):
        why = skip_reason()
        if why:
            raise unittest.SkipTest(why)
        cls.daemon = CupdProcess(cls.overrides, cls.calibrate).start()

    @classmethod
    def tearDownClass(cls):
        code = cls.daemon.stop()
        if code != 0:
            raise AssertionError(f"cupd exited {code}:\n{cls.daemon.output()}")
