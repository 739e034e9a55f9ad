"""The run-time guards end to end (docs/stability.md): a run that goes unstable stops at the
step where a guard sees it, and the launcher shows the participant's message naming the
quantity, the place and the scene parameter to change. Each case is a small scene with a
forced bad parameter; the guards' own unit tests (fluid_tests FluidGuards.*, solid_tests
SolidGuards.*) make every guard fire, these show the messages reach the user.
"""
import re
import unittest

from lbmlsm_testing import SCENARIOS, lbmlsm, scratch

CAVITY = f"{SCENARIOS}/rigid_cavity.textproto"
FILLED = f"{SCENARIOS}/breathing_filled.textproto"
VACUO = f"{SCENARIOS}/breathing_vacuo.textproto"
SMALL = "shell { middle_radius: 8 thickness: 3 }"


def run(name, scene, *fragments):
    return lbmlsm("run", scene, "--out", scratch(name), "--quiet", "--set", SMALL,
                  *[a for f in fragments for a in ("--set", f)])


def failed_step(stderr):
    m = re.search(r"reported an error at step (\d+)", stderr)
    return int(m.group(1)) if m else None


class FluidGuards(unittest.TestCase):
    def test_mach_warning_in_a_strong_cavity_wave(self):
        # delta = 0.9 at low viscosity: the focused wave reaches Mach 0.15 (measured) at the
        # check of step 50: warned once, the run completes.
        r = run("mach-warn", CAVITY, "steps: 55 fluid { initial_density_perturbation: 0.9 "
                "shear_viscosity: 0.005 bulk_viscosity: 0.005 }")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("fluid_solver: fluid guard: warning: Mach number 0.1", r.stderr)
        self.assertIn("at step 50 exceeds Mach 0.1", r.stderr)
        self.assertIn("lattice node", r.stderr)
        self.assertEqual(r.stderr.count("warning: Mach number"), 1)

    def test_impulsive_fast_wall_stops_naming_the_density_and_node(self):
        # The rigid shell starts at v = 0.22 (Mach 0.38, accepted) into fluid set at rest: the
        # compression drives the density negative within 10 steps (measured: step 8).
        r = run("neg-density", CAVITY, "steps: 30 shell { prescribed { kind: TRANSLATION "
                "velocity { x: 0.22 } } } fluid { initial_velocity { x: 0 } initial_density_perturbation: 0 "
                "shear_viscosity: 0.005 bulk_viscosity: 0.005 }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("fluid guard: negative density rho = -", r.stderr)
        self.assertRegex(r.stderr, r"at lattice node \d+ \(i, j, k\) = \(\d+, \d+, \d+\)")
        self.assertIn("fluid.shear_viscosity", r.stderr)
        step = failed_step(r.stderr)
        self.assertIsNotNone(step, r.stderr)
        self.assertLess(step, 30)  # stopped where it happened, not at the end


class SolidGuards(unittest.TestCase):
    def test_light_shell_wall_speed_stops_with_mach(self):
        # rho_s = 0.05: the strained shell springs back at |v| = 0.25 within one step, Mach
        # 0.43 for the fluid beside it: stopped after step 1 with "Mach" and the remedy.
        r = run("light-shell", FILLED, "steps: 20 shell { density: 0.05 }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("solid guard: wall speed |v| = ", r.stderr)
        self.assertIn("Mach", r.stderr)
        self.assertIn("interface LSM node", r.stderr)
        self.assertIn("raise shell.density", r.stderr)
        self.assertEqual(failed_step(r.stderr), 1, r.stderr)

    def test_large_initial_strain_folds_the_lattice(self):
        # eps = 0.45 at R = 8, h = 3 in vacuo: the network folds; the strain guard runs on the
        # last step (20) and finds springs stretched past 50 % (measured 2.1).
        r = run("strain", VACUO, "steps: 20 shell { initial_radial_strain: 0.45 }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("solid guard: spring strain |l - l0|/l0 = ", r.stderr)
        self.assertIn("exceeds 0.5", r.stderr)
        self.assertIn("lower shell.initial_radial_strain", r.stderr)
        self.assertEqual(failed_step(r.stderr), 20, r.stderr)


if __name__ == "__main__":
    unittest.main()
