"""Client.sweep() and examples/sweep_time_zero.py against the real cupd on the simulated lab,
whose world's time zero is off by an offset the daemon is not told: the sweep fit must find
it (PHYSICS.md: Ω = slope·(δt − t0)). The light sees the commanded delay minus
sim.world.delay_zero_offset_fs (sim/include/cup/sim/world.h), so Ω = 0 where the commanded
δt is the offset: that is the time zero the fit must report."""

import os
import re
import subprocess
import sys
import tempfile
import shutil
import unittest

import cupd_client
from cupd_process import SOURCE_DIR, DaemonTestCase

OFFSET_FS = 6.0
EXAMPLE = os.path.join(SOURCE_DIR, "clients", "python", "examples", "sweep_time_zero.py")
SHOT = {"iterations": 5}


class Sweep(DaemonTestCase):
    overrides = {"sim": {"world": {"delay_zero_offset_fs": OFFSET_FS}}}

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.client = cupd_client.Client("127.0.0.1", cls.daemon.port, timeout=120)
        cls.dir = tempfile.mkdtemp(prefix="cupd-pysweep-")

    @classmethod
    def tearDownClass(cls):
        cls.client.close()
        shutil.rmtree(cls.dir, ignore_errors=True)
        super().tearDownClass()

    def test_sweep_blocks_and_calls_back_per_point(self):
        seen = []
        result = self.client.sweep(seen.append, delays_fs=[-20, 0, 20], timeout=300, **SHOT)
        self.assertEqual(result["state"], "done")
        self.assertEqual(result, self.client.sweep_get(sweep_id=result["sweep_id"]))
        self.assertEqual([p["delay_fs"] for p in result["points"]], [-20, 0, 20])
        # one call per point, in order, each with that point
        self.assertEqual([e["point"]["delay_fs"] for e in seen], [-20, 0, 20])
        self.assertEqual([e["done_points"] for e in seen], [1, 2, 3])
        self.assertTrue(all(e["sweep_id"] == result["sweep_id"] for e in seen))
        # Ω changes sign at the time zero, commanded δt = offset = 6 fs: −20 and 0 lie below
        # it, 20 above
        omegas = [p["omega_deg_per_ps"] for p in result["points"]]
        self.assertLess(omegas[0], 0)
        self.assertLess(omegas[1], 0)
        self.assertGreater(omegas[2], 0)

    def test_a_bad_request_raises_before_anything_runs(self):
        with self.assertRaises(cupd_client.InvalidParams) as e:
            self.client.sweep(start_fs=-20, stop_fs=20, step_fs=0)
        self.assertEqual(e.exception.field, "step_fs")

    def test_example_script_finds_the_time_zero(self):
        plot = os.path.join(self.dir, "sweep.png")
        run = subprocess.run([sys.executable, EXAMPLE, "--host", "127.0.0.1", "--port", str(self.daemon.port),
                              "--start-fs", "-40", "--stop-fs", "40", "--step-fs", "20",
                              "--iterations", str(SHOT["iterations"]), "--plot", plot],
                             capture_output=True, text=True, timeout=500)
        self.assertEqual(run.returncode, 0, run.stdout + run.stderr)
        out = run.stdout
        # the table: one row per δt
        rows = re.findall(r"^\s*(-?\d+\.\d)\s+(-?\d+\.\d+)\s+(\d+\.\d+)\s+(-?\d+\.\d+)", out, re.M)
        self.assertEqual([float(r[0]) for r in rows], [-40.0, -20.0, 0.0, 20.0, 40.0], out)
        self.assertEqual(len(re.findall(r"^point \d/5", run.stderr, re.M)), 5, run.stderr)
        # the fit as printed is the daemon's fit, and finds the world's offset
        t0 = float(re.search(r"time zero\s+(-?\d+\.\d+) ±", out).group(1))
        newest = self.client.sweep_list(limit=1)
        newest = newest[0] if isinstance(newest, list) else newest["sweeps"][0]
        fit = self.client.sweep_get(sweep_id=newest["sweep_id"])["fit"]
        self.assertAlmostEqual(t0, fit["time_zero_fs"], delta=0.006)
        self.assertAlmostEqual(t0, OFFSET_FS, delta=0.5, msg=out)
        tau0 = float(re.search(r"τ0 estimate\s+(-?\d+\.\d+) ±", out).group(1))
        self.assertAlmostEqual(tau0, fit["tau0_fs_estimate"], delta=0.006)
        self.assertRegex(out, r"delay_zero_offset_fs 6\.00, fit − truth = [+-]0\.\d\d fs")
        # the plot: a PNG of the size asked for (7 × 4.5 in at 110 dpi)
        with open(plot, "rb") as f:
            image = cupd_client.decode_png(f.read())
        self.assertEqual((image.width, image.height), (770, 495))
        self.assertGreater(len(set(image.values[::97])), 3)  # not a blank canvas


if __name__ == "__main__":
    unittest.main()
