"""The in-vacuo breathing mode through the real processes (coupler + solid_solver).

A small shell (R = 20, h = 6, E = 67.5, rho_s = 11.25) oscillates at the frequency of Eq. (B23).
Tolerance: the paper's Fig. 3 shows the LSM deviation from B23 set by the number of node layers
h (about 9 % at h = 2, under 2 % at h = 10 for R = 50): the shell's surface nodes lack part of
their springs, which softens the membrane, so the simulated frequency is LOW by an amount that
falls like 1/h. This build measures -4.08 % at R = 50, h = 6 (docs/validation.md) and -3.9 % at
R = 20, h = 6; the test asserts the sign and a band of +-1.5 percentage points around -4 %, so a
regression in the solid, the coupling loop or the estimator fails it.
"""
import math
import unittest

import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary

SMALL_SHELL = ["--set", "steps: 800 shell { middle_radius: 20 thickness: 6 }"]


class BreathingVacuo(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("breathing-vacuo")
        cls.result = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--out", cls.out,
                            "--quiet", *SMALL_SHELL)
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)

    def test_run_succeeds_with_only_the_solid_process(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        s = summary(self.out)
        self.assertEqual(s["status"], "completed")
        self.assertEqual(s["processes"], ["solid_solver"])  # in vacuo: no fluid process
        self.assertEqual(s["steps"], 800)
        self.assertIn("breathing frequency: measured omega", self.result.stdout)

    def test_frequency_matches_b23(self):
        s = summary(self.out)
        # Lamb's thin-shell value and B23 differ by O((h/R)^2): B23 must be the reference.
        self.assertGreater(s["frequency_analytic"], s["lamb_frequency"])
        self.assertGreater(s["relative_error"], -0.055,
                           f"measured {s['frequency_measured']}, B23 {s['frequency_analytic']}")
        self.assertLess(s["relative_error"], -0.025,
                        f"measured {s['frequency_measured']}, B23 {s['frequency_analytic']}")

    def test_observables_are_complete_and_conserve_energy(self):
        o = observables(self.out)
        self.assertEqual(len(o["step"]), 801)  # step 0 .. 800
        np.testing.assert_array_equal(o["step"], np.arange(801))
        energy = o["solid_energy"]
        # Velocity Verlet conserves a shadow energy: the energy sampled at whole steps fluctuates
        # (by up to ~(omega*dt)^2/4 of the energy in the fastest modes; the uniform initial strain
        # puts a little energy there; 1.8 % measured at omega_max*dt = 1.35) but must not drift.
        quarter = len(energy) // 4
        drift = (energy[-quarter:].mean() - energy[:quarter].mean()) / energy[0]
        self.assertLess(abs(drift), 1e-3)
        self.assertLess(np.max(np.abs(energy - energy[0])) / energy[0], 0.03)
        # A breathing mode moves no centre of mass.
        self.assertLess(np.max(np.abs(o["center_of_mass"])), 1e-9)
        self.assertLess(np.max(np.abs(o["mean_velocity"])), 1e-12)
        # Initial radial strain 0.01 of R = 20: the displacement starts near +0.2 (b..a mean).
        self.assertAlmostEqual(o["mean_radial_displacement"][0], 0.01 * 20, delta=0.01)


if __name__ == "__main__":
    unittest.main()
