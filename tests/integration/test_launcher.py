"""The launcher and the failure behaviour of the real processes.

Bad input is refused before anything starts, with the file, line and field; a killed process
ends the run promptly with a non-zero exit naming it, and the outputs written so far stay
readable.
"""
import json
import os
import signal
import subprocess
import sys
import time
import unittest

import h5py

from lbmlsm_testing import LAUNCHER, SCENARIOS, lbmlsm, scratch, summary, write_scene

VACUO = f"{SCENARIOS}/breathing_vacuo.textproto"
# Small and long: runs until killed.
LONG_RUN = "steps: 1000000 shell { middle_radius: 12 thickness: 4 } output { progress_every_seconds: 0 }"


def start_long_run(name, *extra):
    out = scratch(name)
    process = subprocess.Popen([sys.executable, LAUNCHER, "run", VACUO, "--out", out, "--set",
                                LONG_RUN, *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    deadline = time.monotonic() + 60
    observables = os.path.join(out, "observables.h5")
    while time.monotonic() < deadline and not os.path.exists(observables):
        time.sleep(0.1)
    time.sleep(1.5)  # let it run a while and flush at least once
    with open(os.path.join(out, "processes.json")) as f:
        pids = {name: info["pid"] for name, info in json.load(f).items()}
    return process, out, pids


class Launcher(unittest.TestCase):
    def test_every_executable_has_help(self):
        build = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(os.path.dirname(LAUNCHER), "..", "build"))
        names = [n for n in os.listdir(os.path.join(build, "bin"))]
        for required in ("coupler", "solid_solver", "bench_solid", "breathing_table"):
            self.assertIn(required, names)
        for name in names:
            r = subprocess.run([os.path.join(build, "bin", name), "--help"], capture_output=True,
                               text=True, timeout=30)
            self.assertEqual(r.returncode, 0, f"{name} --help: {r.stderr}")
            self.assertIn("usage", (r.stdout + r.stderr).lower(), name)
        r = lbmlsm("--help")
        self.assertEqual(r.returncode, 0)
        self.assertIn("run", r.stdout)

    def test_bad_command_line_exits_with_usage_code(self):
        # Exit code 2 (kExitUsage) for a bad command line, 1 is kept for failed runs.
        build = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(os.path.dirname(LAUNCHER), "..", "build"))
        for name in ("coupler", "solid_solver", "fluid_solver", "prescribed_solid"):
            r = subprocess.run([os.path.join(build, "bin", name), "--no-such-option"], capture_output=True,
                               text=True, timeout=30)
            self.assertEqual(r.returncode, 2, f"{name}: {r.stderr}")
            self.assertIn("unknown option --no-such-option", r.stderr)
            r = subprocess.run([os.path.join(build, "bin", name)], capture_output=True, text=True, timeout=30)
            self.assertEqual(r.returncode, 2, f"{name} without arguments: {r.stderr}")

    def test_check_prints_the_plan(self):
        r = lbmlsm("check", VACUO)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("processes: coupler, solid_solver", r.stdout)
        self.assertIn("314712 nodes", r.stdout)  # R = 50, h = 10 shell
        self.assertIn("3 LSM substeps", r.stdout)  # omega_max dt <= 1.8, omega_max = sqrt(12k/M)
        self.assertIn("memory estimate", r.stdout)

    def test_typo_names_file_line_and_field(self):
        d = scratch("typo")
        scene = write_scene(d, "typo.textproto", 'name: "x"\nsteps: 10\nshell {\n  thicknes: 4\n}\n')
        r = lbmlsm("run", scene, "--out", os.path.join(d, "out"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("typo.textproto:4:", r.stderr)
        self.assertIn("thicknes", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(d, "out")), "nothing may start")

    def test_unstable_substeps_refused_before_the_run(self):
        d = scratch("unstable")
        r = lbmlsm("run", VACUO, "--out", os.path.join(d, "out"), "--set", "shell { substeps: 1 }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("shell.substeps = 1", r.stderr)
        self.assertIn("Use substeps >= 3", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(d, "out")), "nothing may start")

    def test_out_of_range_field_refused_with_location(self):
        r = lbmlsm("check", VACUO, "--set", "shell { thickness: 200 }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--set fragment 1", r.stderr)
        self.assertIn("shell.thickness = 200", r.stderr)

    def test_fluid_physics_refused_before_the_run(self):
        filled = f"{SCENARIOS}/breathing_filled.textproto"
        r = lbmlsm("check", filled, "--set", "fluid { shear_viscosity: -0.01 }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("fluid.shear_viscosity = -0.01", r.stderr)
        self.assertIn("allowed shear_viscosity range (0, inf)", r.stderr)
        r = lbmlsm("check", filled, "--set",
                   "fluid { box { origin { x: -30 y: -30 z: -30 } nx: 60 ny: 60 nz: 60 } }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("does not fit in the fluid box", r.stderr)
        self.assertIn("--set fragment 1", r.stderr)  # located: the box came from the fragment
        r = lbmlsm("check", filled)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("processes: coupler, solid_solver, fluid_solver", r.stdout)
        self.assertIn("lambda = -1, lambda_B = -1", r.stdout)

    def test_tcp_transport(self):
        out = scratch("tcp")
        r = lbmlsm("run", VACUO, "--out", out, "--transport", "tcp", "--quiet", "--set",
                   "steps: 50 shell { middle_radius: 10 thickness: 4 }")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(summary(out)["steps"], 50)

    def assert_outputs_readable(self, out):
        s = summary(out)
        self.assertEqual(s["status"], "failed")
        self.assertGreater(s["steps"], 0)
        with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
            steps = f["observables/step"][:]
            self.assertGreater(len(steps), 1)
            self.assertEqual(int(steps[0]), 0)

    def test_killed_solid_ends_the_run_promptly(self):
        process, out, pids = start_long_run("kill-solid")
        # The observables can be read while the run goes on (the writer holds no file lock).
        with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
            self.assertGreater(len(f["observables/step"][:]), 1)
        os.kill(pids["solid_solver"], signal.SIGKILL)
        start = time.monotonic()
        _, stderr = process.communicate(timeout=30)
        elapsed = time.monotonic() - start
        self.assertLess(elapsed, 10.0)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn("solid_solver was killed by signal SIGKILL", stderr)
        # A receive or the next send notices first; both say "disconnected (process ended ...".
        self.assertRegex(stderr, r"solid_solver(: it has)? disconnected \(process ended")
        self.assert_outputs_readable(out)

    def test_killed_coupler_stops_the_solver(self):
        process, out, pids = start_long_run("kill-coupler")
        os.kill(pids["coupler"], signal.SIGKILL)
        start = time.monotonic()
        _, stderr = process.communicate(timeout=30)
        self.assertLess(time.monotonic() - start, 10.0)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn("coupler was killed by signal SIGKILL", stderr)
        self.assertIn("the coupler went away", stderr)
        # The observables flushed before the kill stay readable.
        with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
            self.assertGreater(len(f["observables/step"][:]), 1)

    def test_interrupt_stops_all_processes_cleanly(self):
        process, out, pids = start_long_run("interrupt")
        process.send_signal(signal.SIGINT)
        start = time.monotonic()
        process.communicate(timeout=30)
        self.assertLess(time.monotonic() - start, 10.0)
        self.assertNotEqual(process.returncode, 0)
        s = summary(out)
        self.assertEqual(s["status"], "interrupted")
        for pid in pids.values():
            with self.assertRaises(ProcessLookupError):
                os.kill(pid, 0)


if __name__ == "__main__":
    unittest.main()
