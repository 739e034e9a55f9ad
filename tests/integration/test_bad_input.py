"""Bad input is refused before the run, with the field, the participant and the reason
(docs/stability.md, "Bad input"): a typo suggests the nearest field name, an out-of-range
value names its range, and a scene field that the chosen participant does not implement is
refused both by `lbmlsm check` (from the participant's --check capabilities) and by the
coupler after the participant's Hello (for a participant started elsewhere).
"""
import os
import shlex
import subprocess
import sys
import time
import unittest

from lbmlsm_testing import LAUNCHER, REPO, SCENARIOS, lbmlsm, scratch

CAVITY = f"{SCENARIOS}/rigid_cavity.textproto"
FILLED = f"{SCENARIOS}/breathing_filled.textproto"
SMALL = "steps: 5 shell { middle_radius: 8 thickness: 3 }"
WALL = "wall { position: -20 cutoff: -18 }"  # cutoff above the wall (validate_scene)
PYTHON_SOLID = f"{sys.executable} {REPO}/clients/python/prescribed_solid.py"


class BeforeTheRun(unittest.TestCase):
    def test_typo_suggests_the_nearest_field(self):
        r = lbmlsm("check", FILLED, "--set", "fluid { bulk_viscosty: 0.1 }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--set fragment 1", r.stderr)
        self.assertIn("did you mean `bulk_viscosity`?", r.stderr)

    def test_cutoff_below_half_diagonal_is_refused(self):
        r = lbmlsm("check", FILLED, "--set", "coupling { cutoff: 0.5 }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("coupling.cutoff = 0.5: allowed range [sqrt(3)/2", r.stderr)

    def test_more_memory_than_the_host_has_is_refused(self):
        # A 1200^3 box (1.7e9 nodes, below the 2^31 index limit) needs ~260 GB for the fluid.
        r = lbmlsm("check", FILLED, "--set", "shell { middle_radius: 8 thickness: 3 }", "--set",
                   "fluid { box { origin { x: -600 y: -600 z: -600 } nx: 1200 ny: 1200 nz: 1200 } }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("more than this host's", r.stderr)
        self.assertIn("fluid.box", r.stderr)

    def test_wall_with_a_prescribed_solid_is_refused_by_check(self):
        # prescribed_solid does not implement the wall: its own --check refuses the field, naming
        # it and why (no force acts on prescribed nodes); its plan does not list "wall" either
        # (the capability refusal, checked after the handshake below).
        r = lbmlsm("check", CAVITY, "--set", SMALL, "--set", WALL)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("wall: prescribed_solid does not implement walls", r.stderr)
        self.assertIn("no force acts on them", r.stderr)  # why
        # The same scene without the wall is accepted (the refusal is the wall's).
        r = lbmlsm("check", CAVITY, "--set", SMALL)
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_python_solid_lists_its_capabilities(self):
        out = scratch("py-strain")
        r = lbmlsm("run", CAVITY, "--out", out, "--quiet", "--set", SMALL, "--set",
                   "shell { initial_radial_strain: 0.01 }", "--solid-command", PYTHON_SOLID)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("the scene sets shell.initial_radial_strain, which prescribed_solid_py does "
                      "not implement", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "summary.json")), "nothing may start")


class AfterTheHandshake(unittest.TestCase):
    def test_coupler_refuses_a_participant_that_lacks_the_capability(self):
        # --external: the launcher cannot run the participant's --check, so the coupler refuses
        # the scene after the participant's Hello, naming the field, the participant and why.
        out = scratch("cap-external")
        launcher = subprocess.Popen(
            [sys.executable, LAUNCHER, "run", CAVITY, "--out", out, "--quiet", "--set", SMALL,
             "--set", WALL, "--external", "solid", "--connect-timeout", "60"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        command, lines = None, []
        deadline = time.monotonic() + 60
        while command is None and time.monotonic() < deadline:
            line = launcher.stderr.readline()
            if not line:
                break
            lines.append(line)
            if "start it with: " in line:
                command = line.split("start it with: ", 1)[1].strip()
        self.assertIsNotNone(command, "".join(lines))
        solid = subprocess.run(shlex.split(command), capture_output=True, text=True, timeout=120)
        rest = launcher.stderr.read()
        launcher.wait(timeout=60)
        launcher.stdout.close()
        launcher.stderr.close()
        self.assertEqual(launcher.returncode, 1, rest)
        self.assertIn("coupler: run failed before the first step", rest)
        self.assertIn('the scene sets wall, which prescribed_solid does not implement (its Hello '
                      'does not list the "wall" capability', rest)
        # The participant was shut down, not left waiting (exit 0 after Shutdown, protocol).
        self.assertEqual(solid.returncode, 0, solid.stderr)


if __name__ == "__main__":
    unittest.main()
