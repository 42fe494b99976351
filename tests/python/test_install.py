"""``pip install`` of clients/python into a fresh venv (the system's pip, seen through
--system-site-packages, saves ensurepip's half minute), offline: with --no-build-isolation pip
builds with the setuptools already installed (Debian's python3-setuptools) instead of
fetching one (with isolation it would try PyPI: README, "Python client"). The package is
copied first, because setuptools writes build/ and *.egg-info/ beside the sources."""

import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

SOURCE_DIR = os.environ.get("CUP_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
PACKAGE = os.path.join(SOURCE_DIR, "clients", "python")


class Install(unittest.TestCase):
    def test_pip_install_offline_into_a_venv(self):
        if not all(importlib.util.find_spec(m) for m in ("pip", "venv")):
            self.skipTest("this Python has no venv or pip (Debian: apt install python3-venv python3-pip)")
        with tempfile.TemporaryDirectory(prefix="cupd-pyinstall-") as tmp:
            source = os.path.join(tmp, "src")
            shutil.copytree(PACKAGE, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
            env_dir = os.path.join(tmp, "venv")
            subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", env_dir], check=True, timeout=120)
            python = os.path.join(env_dir, "bin", "python")
            env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # only what pip put there
            env["PIP_NO_INDEX"] = "1"  # offline: nothing may come from an index
            installed = subprocess.run([python, "-m", "pip", "install", "--no-build-isolation", "--no-deps", source],
                                 capture_output=True, text=True, timeout=240, env=env)
            self.assertEqual(installed.returncode, 0, installed.stdout + installed.stderr)
            probe = subprocess.run([python, "-c", "import cupd_client, sys; print(cupd_client.__file__); "
                                    "print(cupd_client.__version__); print(cupd_client.Client.__name__)"],
                                   capture_output=True, text=True, timeout=60, env=env, cwd=tmp)
            self.assertEqual(probe.returncode, 0, probe.stderr)
            where, version, name = probe.stdout.split()
            self.assertTrue(where.startswith(env_dir), where)  # the installed copy, not the sources
            self.assertEqual(version, "0.1.0")
            self.assertEqual(name, "Client")


if __name__ == "__main__":
    unittest.main()
