"""The coupling trace beyond the happy path: traces that cannot be replayed are refused with the
reason, a trace survives kill -9 of the fluid process and is readable while and after the run,
the recording options are checked, and scripts/plot_trace.py draws a node's exchanged force.
"""
import json
import os
import signal
import subprocess
import sys
import time
import unittest

import h5py
import numpy as np

from lbmlsm_testing import LAUNCHER, REPO, SCENARIOS, lbmlsm, scratch

SCENE = f"{SCENARIOS}/breathing_filled.textproto"
SHELL = "shell { middle_radius: 12 thickness: 4 }"
PLOT = os.path.join(REPO, "scripts", "plot_trace.py")


class TraceRobustness(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = scratch("trace-robustness")

    def record(self, name, steps, *options):
        out = os.path.join(self.dir, name)
        trace = os.path.join(self.dir, f"{name}.h5")
        r = lbmlsm("run", SCENE, "--out", out, "--quiet", "--set", f"steps: {steps} {SHELL}",
                   "--record", trace, *options)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        return trace

    def test_gapped_trace_is_refused(self):
        trace = self.record("every2", 6, "--record-every", "2")
        with h5py.File(trace, "r") as f:
            np.testing.assert_array_equal(f["steps/step"][:], [1, 3, 5])
        r = lbmlsm("replay", trace, "--side", "fluid")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("has gaps (record_every = 2", r.stderr)
        self.assertIn("checkpoint", r.stderr)
        self.assertNotIn("matched", r.stdout)

    def test_trace_not_starting_at_step_1_is_refused(self):
        trace = self.record("from3", 5, "--record-steps", "3:4")
        with h5py.File(trace, "r") as f:
            np.testing.assert_array_equal(f["steps/step"][:], [3, 4])
        r = lbmlsm("replay", trace, "--side", "solid")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("starts at step 3", r.stderr)
        self.assertIn("checkpoint", r.stderr)

    def test_bad_record_options_are_refused(self):
        r = lbmlsm("run", SCENE, "--out", os.path.join(self.dir, "bad"), "--quiet", "--set", f"steps: 2 {SHELL}",
                   "--record", os.path.join(self.dir, "bad.h5"), "--record-steps", "5:2")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--record-steps 5:2", r.stdout + r.stderr)
        r = lbmlsm("run", SCENE, "--out", os.path.join(self.dir, "bad"), "--record-every", "2")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("needs --record", r.stderr)

    def start_and_kill(self, name, victim):
        """Starts a long run with a trace, waits until the live trace shows 5 steps, kill -9s
        `victim`; returns (trace, steps seen live, launcher stderr, launcher exit code)."""
        out = os.path.join(self.dir, name)
        trace = os.path.join(self.dir, f"{name}.h5")
        os.makedirs(out, exist_ok=True)
        run = subprocess.Popen([sys.executable, LAUNCHER, "run", SCENE, "--out", out, "--quiet",
                                "--set", f"steps: 5000 {SHELL}", "--record", trace,
                                "--heartbeat-timeout", "2"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            # The trace is readable while the run goes on (no file lock, flushed every 2 s).
            live_steps = 0
            deadline = time.monotonic() + 60
            while live_steps < 5 and time.monotonic() < deadline and run.poll() is None:
                time.sleep(0.5)
                try:
                    with h5py.File(trace, "r") as f:
                        live_steps = len(f["steps/step"])
                except (OSError, KeyError):
                    pass
            self.assertGreaterEqual(live_steps, 5, "the live trace never showed 5 steps")
            with open(os.path.join(out, "processes.json")) as f:
                pid = json.load(f)[victim]["pid"]
            os.kill(pid, signal.SIGKILL)
            _, stderr = run.communicate(timeout=60)
        finally:
            if run.poll() is None:
                run.kill()
        return trace, live_steps, stderr, run.returncode

    def test_trace_survives_kill_of_the_coupler(self):
        # The writer itself dies: the file holds what the last flush (<= 2 s before) wrote.
        trace, live_steps, _, code = self.start_and_kill("coupler-killed", "coupler")
        self.assertNotEqual(code, 0)
        with h5py.File(trace, "r") as f:
            self.assertEqual(f.attrs["status"], b"running")
            steps = f["steps/step"][:]
            m = len(steps)
            self.assertGreaterEqual(m, live_steps)
            np.testing.assert_array_equal(steps, np.arange(1, m + 1))
            forces = f["fluid_forces/forces"]
            self.assertGreaterEqual(forces.shape[0], m)
            self.assertTrue(np.all(np.isfinite(forces[m - 1])))
            self.assertGreater(np.abs(forces[m - 1]).max(), 0)

    def test_trace_survives_kill_of_the_fluid(self):
        trace, live_steps, stderr, code = self.start_and_kill("fluid-killed", "fluid_solver")
        self.assertNotEqual(code, 0)
        self.assertIn("fluid_solver", stderr)
        with h5py.File(trace, "r") as f:
            self.assertEqual(f.attrs["status"], b"failed")
            self.assertIn(b"fluid_solver", f.attrs["error"])
            steps = f["steps/step"][:]
            m = len(steps)
            self.assertGreaterEqual(m, live_steps)
            np.testing.assert_array_equal(steps, np.arange(1, m + 1))
            for name in ("solid_state/positions", "solid_state/velocities", "fluid_forces/forces"):
                values = f[name][:m]
                self.assertTrue(np.all(np.isfinite(values)), name)
            self.assertGreater(np.abs(f["fluid_forces/forces"][m - 1]).max(), 0)
        # What was recorded before the kill still replays.
        r = lbmlsm("replay", trace, "--side", "fluid", "--quiet")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn(f"replay: matched {m} steps bit for bit", r.stdout)

    def test_plot_trace_draws_a_png(self):
        trace = self.record("plot", 8)
        h = subprocess.run([sys.executable, PLOT, "--help"], capture_output=True, text=True)
        self.assertEqual(h.returncode, 0)
        self.assertIn("--node", h.stdout)
        png = os.path.join(self.dir, "node.png")
        r = subprocess.run([sys.executable, PLOT, trace, "--node", "3000", "--quantity", "force", "velocity",
                            "--out", png], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(png, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertGreater(os.path.getsize(png), 5000)
        bad = subprocess.run([sys.executable, PLOT, trace, "--node", "99999999", "--out", png],
                             capture_output=True, text=True)
        self.assertNotEqual(bad.returncode, 0)
        self.assertIn("not an interface node", bad.stderr)


if __name__ == "__main__":
    unittest.main()
