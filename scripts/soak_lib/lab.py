"""The cupd under test: started, killed and restarted on one data dir; its RSS and fds sampled.

Only the main thread starts cupd, because each cupd is tied to the thread that forked it
(PR_SET_PDEATHSIG, through setpriv): whatever way the soak ends, even by SIGKILL, its cupd goes
with it.
"""
import os
import re
import shutil
import signal
import subprocess
import threading
import time

# setpriv(1) sets the death signal and execs, where a preexec_fn would run Python between fork
# and exec in a process with threads.
_SETPRIV = shutil.which("setpriv")


def proc_status(pid):
    """(VmRSS KiB, open fds, RssAnon KiB, threads) of pid, or None once it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            fields = dict(line.split(":", 1) for line in f if ":" in line)
        return (int(fields["VmRSS"].split()[0]), len(os.listdir(f"/proc/{pid}/fd")),
                int(fields["RssAnon"].split()[0]), int(fields["Threads"]))
    except (OSError, KeyError, ValueError):
        return None


class Daemon:
    def __init__(self, binary, config, data_dir, log_path, gen):
        self.gen, self.log_path = gen, log_path
        self.log = open(log_path, "w+b")
        argv = [binary, "--config", config, "--data-dir", data_dir]
        if _SETPRIV:
            argv = [_SETPRIV, "--pdeathsig", "KILL", "--"] + argv
        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=self.log,
                                     stderr=subprocess.STDOUT)
        self.pid = self.proc.pid
        self.port = None
        self.started = time.monotonic()
        self.expected_exit = False

    def wait_listening(self, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            # "cupd listening on" is main()'s own line, printed once the API is served.
            m = re.search(rb"cupd listening on [0-9.]+:(\d+)", self.log_text())
            if m:
                self.port = int(m.group(1))
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.1)
        return False

    def log_text(self):
        with open(self.log_path, "rb") as f:
            return f.read()

    def log_tail(self, lines=25):
        text = self.log_text().decode("utf-8", "replace").splitlines()
        return "\n".join("    | " + line for line in text[-lines:])

    def kill(self, sig=signal.SIGKILL):
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(sig)
            except OSError:
                pass


class Lab:
    """The current cupd, and what clients need to follow it across a kill."""

    def __init__(self, binary, config, data_dir, work):
        self.binary, self.config, self.data_dir, self.work = binary, config, data_dir, work
        self.cond = threading.Condition()
        self.daemons = []
        self.deaths = 0  # raised before each SIGKILL, so a connection's EOF can be attributed
        self.stopping = threading.Event()
        self.hard_deadline = float("inf")
        # Shots seen starting and ending, per daemon, from the monitoring observer's events.
        self.shots_started = {}
        self.shots_ended = {}
        # (seconds since the soak began, daemon gen, pid, RSS KiB, fds, anonymous RSS KiB, threads)
        self.samples = []
        self.t0 = time.monotonic()

    @property
    def daemon(self):
        return self.daemons[-1] if self.daemons else None

    def start(self, timeout=60):
        gen = len(self.daemons) + 1
        d = Daemon(self.binary, self.config, self.data_dir, os.path.join(self.work, f"cupd-{gen}.log"),
                   gen)
        if not d.wait_listening(timeout):
            d.kill()
            raise RuntimeError(f"cupd {gen} did not start listening within {timeout} s "
                               f"(exit status {d.proc.poll()}):\n{d.log_tail()}")
        with self.cond:
            self.daemons.append(d)
            self.cond.notify_all()
        return d

    def current(self):
        with self.cond:
            d = self.daemon
            return d.port, d.gen

    def wait_for_new(self, gen, timeout):
        """Waits until a daemon newer than gen serves; False at timeout or when stopping."""
        deadline = time.monotonic() + timeout
        with self.cond:
            while self.daemon.gen == gen and not self.stopping.is_set():
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(min(left, 0.5))
            return self.daemon.gen != gen

    def sigkill(self):
        d = self.daemon
        with self.cond:
            self.deaths += 1
            d.expected_exit = True
        d.kill(signal.SIGKILL)
        d.proc.wait(30)
        return d

    def died_since(self, gen, deaths_at_connect):
        """Did daemon gen die (killed by us, or crashed) after a connection to it was made?"""
        if self.deaths != deaths_at_connect:
            return True
        d = self.daemons[gen - 1]
        # A crashing process closes its sockets a moment before it can be reaped.
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline:
            if d.proc.poll() is not None:
                return True
            time.sleep(0.05)
        return False

    def on_shot_event(self, gen, topic, data):
        if not isinstance(data, dict):
            return
        shot_id = data.get("shot_id") or (data.get("data") or {}).get("shot_id")
        if not isinstance(shot_id, str):
            return
        with self.cond:
            if topic == "shot.started":
                self.shots_started.setdefault(gen, []).append(shot_id)
            elif topic in ("shot.done", "shot.failed"):
                self.shots_ended.setdefault(gen, set()).add(shot_id)

    def in_flight_at_death(self, gen):
        """The shot that daemon gen was taking, if any: the job runner runs one at a time, so
        only the last one started can be in flight (a failed shot's event need not name it)."""
        with self.cond:
            started = self.shots_started.get(gen)
            if not started or started[-1] in self.shots_ended.get(gen, set()):
                return set()
            return {started[-1]}

    def sample(self):
        d = self.daemon
        s = proc_status(d.pid)
        if s:
            self.samples.append((time.monotonic() - self.t0, d.gen, d.pid, *s))

    def stop_all(self):
        for d in self.daemons:
            d.kill(signal.SIGKILL)
