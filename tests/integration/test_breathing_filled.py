"""The fluid-filled breathing mode through the real processes (coupler + solid_solver +
fluid_solver): paper Sec. III A at small scale (R = 16, h = 6, E = 25/16, rho_s = 11.25,
rho_f = 1, eta = 1/6, eta_B = 1/9), against this project's solution of Eq. (B27).

Tolerance: with h = 6 the spring network alone is 4.1 % soft (in-vacuo deviation from B23 at
h = 6, docs/validation.md); the fluid adds the bounce-back wall's half-cell uncertainty. This
build measures -3.75 %; the test requires (-5.5 %, -2 %).
"""
import unittest

import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary


class BreathingFilled(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("breathing-filled")
        cls.result = lbmlsm("run", f"{SCENARIOS}/breathing_filled.textproto", "--out", cls.out,
                            "--quiet", "--set", "steps: 1200 shell { middle_radius: 16 thickness: 6 }")
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)

    def test_runs_both_solvers(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        s = summary(self.out)
        self.assertEqual(s["processes"], ["solid_solver", "fluid_solver"])
        self.assertEqual(s["frequency_analytic_equation"], "B27")

    def test_frequency_matches_b27(self):
        s = summary(self.out)
        self.assertGreater(s["relative_error"], -0.055, s["frequency_measured"])
        self.assertLess(s["relative_error"], -0.02, s["frequency_measured"])
        # The enclosed fluid resists the volume change and stiffens the breathing mode:
        # B27 is 1.26 x Lamb's in-vacuo value for this shell; the simulation must show it.
        self.assertGreater(s["frequency_measured"], 1.15 * s["lamb_frequency"])

    def test_no_net_force_and_bounded_mass_swing(self):
        o = observables(self.out)
        # Cubic symmetry: the fluid's net force on the shell cancels to round-off.
        self.assertLess(np.max(np.abs(o["force_on_solid"])), 1e-9)
        self.assertLess(np.max(np.abs(o["center_of_mass"])), 1e-9)
        # The wall moves by less than a lattice spacing, so no node is created: the moving
        # bounce-back term alone changes the mass of the fixed fluid node set, by about the
        # relative volume change 3 u/b (u <= 0.17, b = 13 here: 3.9 %), and it comes back.
        mass = o["fluid_mass"]
        self.assertLess(np.max(np.abs(mass - mass[0])) / mass[0], 0.06)
        self.assertLess(abs(mass[-1] - mass[0]) / mass[0], 0.02)
        self.assertEqual(np.nansum(o["created_mass"]), 0.0)
        # The drift that matters: the mass averaged over a breathing period. This build: the
        # period means of periods 2..8 lie within 1.4e-4 of M(0) of each other (period 1 holds
        # the start-up transient); the test allows 5e-4 (docs/validation.md, "Fluid mass").
        period = 2 * np.pi / summary(self.out)["frequency_measured"]
        step = o["step"]
        means = [mass[(step >= k * period) & (step < (k + 1) * period)].mean() / mass[0]
                 for k in range(1, int(step[-1] // period))]
        self.assertGreaterEqual(len(means), 5)
        self.assertLess(max(means) - min(means), 5e-4, means)


if __name__ == "__main__":
    unittest.main()
