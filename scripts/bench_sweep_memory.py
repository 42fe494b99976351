"""The body of scripts/bench-sweep-memory: one long sweep against a fresh cupd, its RSS sampled.

Standard library only. cupd gets a temporary data dir and config (the embedded default with a
free port); it calibrates at start as usual, and the sweep starts once that job has finished.
"""
import argparse
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


class Rpc:
    def __init__(self, port):
        self.sock = socket.create_connection(("127.0.0.1", port))
        self.file = self.sock.makefile("rwb")
        self.next_id = 0
        self.events = []

    def call(self, method, params=None):
        self.next_id += 1
        line = json.dumps({"jsonrpc": "2.0", "id": self.next_id, "method": method, "params": params or {}})
        self.file.write((line + "\n").encode())
        self.file.flush()
        while True:
            msg = json.loads(self.file.readline())
            if msg.get("id") == self.next_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg["result"]
            self.events.append(msg)

    def event(self):
        if self.events:
            return self.events.pop(0)
        line = self.file.readline()
        if not line:
            raise RuntimeError("cupd closed the connection")
        return json.loads(line)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cupd", default=os.path.join(here, "..", "build", "bin", "cupd"))
    ap.add_argument("--points", type=int, default=500)
    ap.add_argument("--every", type=int, default=25)
    ap.add_argument("--iterations", type=int, default=60)
    ap.add_argument("--keep-data", action="store_true")
    a = ap.parse_args()

    work = tempfile.mkdtemp(prefix="cupd-bench-sweep-")
    data_dir = os.path.join(work, "data")
    # The embedded default (config/sim.json: the simulated lab in-process) with a free port, a
    # data dir of its own and room for the points.
    with open(os.path.join(here, "..", "config", "sim.json")) as f:
        config = json.load(f)
    config.update({"listen": "127.0.0.1:0", "data_dir": data_dir,
                   "limits": {"max_sweep_points": max(1000, a.points)}})
    with open(os.path.join(work, "config.json"), "w") as f:
        json.dump(config, f)
    log = open(os.path.join(work, "cupd.log"), "w+")
    proc = subprocess.Popen([a.cupd, "--config", os.path.join(work, "config.json")],
                            stdout=log, stderr=subprocess.STDOUT)
    try:
        port = None
        deadline = time.time() + 120
        while port is None and time.time() < deadline:
            if proc.poll() is not None:
                sys.exit(f"cupd exited: see {log.name}")
            log.seek(0)
            m = re.search(r"cupd listening on [0-9.]+:(\d+)", log.read())  # not a simulator's line
            if m:
                port = int(m.group(1))
            else:
                time.sleep(0.2)
        rpc = Rpc(port)
        while rpc.call("system.status")["job"] is not None:  # the start-up calibration
            time.sleep(0.5)
        rpc.call("events.subscribe", {"topics": ["sweep.point", "sweep.state"]})
        # a.points delays across ±100 fs, one shot each
        step = 200.0 / max(1, a.points - 1)
        delays = [-100.0 + k * step for k in range(a.points)]
        baseline = rss_kib(proc.pid)
        started = time.time()
        sweep = rpc.call("sweep.start", {"delays_fs": delays, "iterations": a.iterations})
        sid = sweep["sweep_id"]
        samples = [(0, baseline)]
        print(f"cupd pid {proc.pid}, sweep {sid}: {a.points} points, {a.iterations} iterations; "
              f"RSS before {baseline / 1024:.1f} MiB", flush=True)
        state = "running"
        while state == "running":
            ev = rpc.event()
            p = ev.get("params", {})
            d = p.get("data", {})
            if d.get("sweep_id") != sid:
                continue
            if p.get("topic") == "sweep.point":
                n = d["done_points"]
                if n % a.every == 0 or n == a.points:
                    r = rss_kib(proc.pid)
                    samples.append((n, r))
                    rate = n / ((time.time() - started) / 60)
                    print(f"  point {n:4d}: RSS {r / 1024:7.1f} MiB  ({rate:.1f} points/min)", flush=True)
            elif p.get("topic") == "sweep.state":
                state = d["state"]
        elapsed = time.time() - started
        final = rpc.call("sweep.get", {"sweep_id": sid})
        after = [r for n, r in samples if n > 0]
        print(f"sweep {state}: {final['done_points']} points, {final['ok_points']} ok, in {elapsed:.0f} s "
              f"({final['done_points'] / (elapsed / 60):.1f} points/min)")
        if after:
            first, last, peak = after[0], after[-1], max(after)
            print(f"RSS (MiB): before {baseline / 1024:.1f}, first sample {first / 1024:.1f}, "
                  f"last {last / 1024:.1f}, max {peak / 1024:.1f}; last − first {(last - first) / 1024:+.1f}")
        if final.get("fit"):
            f = final["fit"]
            print(f"fit: time zero {f['time_zero_fs']:.3f} ± {f['time_zero_stderr_fs']:.3f} fs, "
                  f"τ0 {f['tau0_fs_estimate']:.2f} ± {f['tau0_stderr_fs']:.2f} fs")
        shots = os.path.join(data_dir, "shots")
        names = os.listdir(shots)
        h5 = [n for n in names if n.endswith(".h5")]
        h5_bytes = sum(os.path.getsize(os.path.join(shots, n)) for n in h5)
        all_bytes = sum(os.path.getsize(os.path.join(shots, n)) for n in names)
        print(f"disk: {all_bytes / 1e6:.0f} MB in DATA_DIR/shots; {len(h5)} HDF5 files, "
              f"{h5_bytes / max(1, len(h5)) / 1e6:.2f} MB each (the rest: pictures)")
    finally:
        proc.terminate()
        proc.wait(timeout=60)
        if not a.keep_data:
            shutil.rmtree(work, ignore_errors=True)
        else:
            print(f"data kept in {work}")


if __name__ == "__main__":
    main()
