"""The fluid-filled breathing mode through the real processes (coupler + solid_solver +
fluid_solver): paper Sec. III A at small scale (R = 16, h = 6, E = 25/16, rho_s = 11.25,
rho_f = 1, eta = 1/6, eta_B = 1/9), against this project's solution of Eq. (B27).

Reference: B27 for a shell as stiff as the simulated spring network. With h = 6 the network is
4.34 % softer than the continuum in vacuo (its own normal mode against B23, computed
independently by spring_network_modes.py); in vacuo omega scales exactly with c_s, so the
network behaves as a continuum shell with c_s' = 0.9566 c_s, and B27 at c_s' is what the
filled run should give, up to the fluid's own boundary error. That error falls like 1/R (a
fraction of a cell in the wall's position): -0.99 % here and -0.314 % at the paper's R = 50,
h = 10 (docs/validation.md: measured 0.0171631, B27 at the network's c_s' = 0.9754 c_s gives
0.0172171), R x error = -0.159 and -0.157. The test requires R x error in (-0.21, -0.11), i.e.
-0.69 % .. -1.31 % here; an error of 1 % in B27's root or 3 % in the shell's stiffness fails it.
(c_s' at R = 50 is from the measured in-vacuo error at h = 10, -2.46 %, docs/validation.md Fig. 3.)

A second run at eta_B = 1 checks paper Fig. 5: the damping rises with eta_B at the rate the
mode's bulk-viscous dissipation gives (test_damping_rises_with_bulk_viscosity).
"""
import csv
import os
import subprocess
import unittest

import numpy as np

import elastic_sphere_modes
import spring_network_modes
from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary

R, H, E, RHO_S, RHO_F = 16, 6, 25 / 16, 11.25, 1.0
C_F = 1 / np.sqrt(3)
BULK_VISCOSITY, BULK_VISCOSITY_HIGH = 1 / 9, 1.0


def breathing_table(sound_speed_ratio):
    """The first row of build/bin/breathing_table at c_s/c_f = sound_speed_ratio (omega R / c_f
    of B23 and B27 by name)."""
    table = os.path.join(os.environ["LBMLSM_BUILD_DIR"], "bin", "breathing_table")
    out = subprocess.run([table, "--R", str(R), "--h", str(H), "--rho-s", str(RHO_S),
                          "--rho-f", str(RHO_F), "--points", "2", "--ratio-min",
                          repr(sound_speed_ratio), "--ratio-max", repr(sound_speed_ratio + 1),
                          "--branches", "2"], capture_output=True, text=True, check=True).stdout
    return {k: float(v) for k, v in next(csv.DictReader(out.splitlines())).items()}


class BreathingFilled(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("breathing-filled")
        cls.result = lbmlsm("run", f"{SCENARIOS}/breathing_filled.textproto", "--out", cls.out,
                            "--quiet", "--set", f"steps: 1200 shell {{ middle_radius: {R} "
                                                f"thickness: {H} }}")
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)
        # Fig. 5 at small scale: the same shell with eta_B = 1 instead of 1/9.
        cls.out_bulk = scratch("breathing-filled-bulk")
        cls.result_bulk = lbmlsm("run", f"{SCENARIOS}/breathing_filled.textproto", "--out",
                                 cls.out_bulk, "--quiet", "--set",
                                 f"steps: 1200 shell {{ middle_radius: {R} thickness: {H} }} "
                                 f"fluid {{ bulk_viscosity: {BULK_VISCOSITY_HIGH} }}")
        if cls.result_bulk.returncode != 0:
            print(cls.result_bulk.stdout, cls.result_bulk.stderr)

    def test_runs_both_solvers(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        s = summary(self.out)
        self.assertEqual(s["processes"], ["solid_solver", "fluid_solver"])
        self.assertEqual(s["frequency_analytic_equation"], "B27")

    def test_rings_on_the_lowest_branch(self):
        s = summary(self.out)
        self.assertEqual(s["frequency_analytic_branch"], 0)
        self.assertEqual(s["relative_error_lowest_branch"], s["relative_error"])
        # Branch 1 is at 3.9x branch 0: ringing there would be a 75 % error against branch 0.
        self.assertGreater(s["frequency_analytic_branches"][1], 3 * s["frequency_analytic"])
        self.assertLess(abs(s["relative_error_lowest_branch"]), 0.06)

    def test_analytic_branches_solve_the_boundary_value_problem(self):
        # The report's B27 roots against the boundary conditions themselves (independent numpy
        # code, elastic_sphere_modes.py): residual <= 3e-13 here, >= 1.6e-3 1 % off.
        s = summary(self.out)
        for omega in s["frequency_analytic_branches"]:
            self.assertLess(elastic_sphere_modes.boundary_residual(
                omega, R, H, s["solid_sound_speed"], RHO_S, RHO_F, C_F), 1e-9, omega)

    def test_frequency_matches_b27_for_the_networks_stiffness(self):
        s = summary(self.out)
        c_s = np.sqrt(6 * E / (5 * RHO_S))
        self.assertAlmostEqual(s["solid_sound_speed"], c_s, delta=1e-12)
        mode = spring_network_modes.breathing_mode(R, H, E, RHO_S)
        self.assertLess(mode["converged"], 1e-8)
        continuum = breathing_table(c_s / C_F)
        self.assertAlmostEqual(continuum["filled_1"] * C_F / R, s["frequency_analytic"],
                               delta=1e-12)
        softening = mode["omega"] / (continuum["vacuo_1"] * C_F / R)  # 0.9566
        self.assertLess(softening, 1.0)
        expected = breathing_table(softening * c_s / C_F)["filled_1"] * C_F / R
        error = s["frequency_measured"] / expected - 1
        self.assertGreater(R * error, -0.21, (s["frequency_measured"], expected))
        self.assertLess(R * error, -0.11, (s["frequency_measured"], expected))
        # The enclosed fluid resists the volume change and stiffens the breathing mode:
        # B27 is 1.26 x Lamb's in-vacuo value for this shell; the simulation must show it.
        self.assertGreater(s["frequency_measured"], 1.15 * s["lamb_frequency"])

    def test_damping_rises_with_bulk_viscosity(self):
        # Paper Fig. 5: the breathing mode's damping grows with eta_B. To first order in the
        # viscosity, the damping rate is the mode's time-averaged dissipation over twice its
        # energy, and the bulk-viscous part of it is eta_B int (div v)^2 dV / (2 int rho v^2 dV)
        # (fluid and shell; elastic_sphere_modes.bulk_damping_slope, the B27 mode at the
        # network's stiffness: 1.2078e-3 per unit eta_B). The shear part and the wall losses do
        # not depend on eta_B and cancel in the difference of the two runs. The lattice's bulk
        # stress relaxes over tau_B = 3 eta_B / (2 rho c_f^2) steps (Eq. 5: tau_B = -1/lambda_B
        # - 1/2), so at frequency omega it acts as eta_B / (1 + (omega tau_B)^2) (a Maxwell
        # fluid): -4.2 % at eta_B = 1 here. Paper scale (R = 50, docs/validation.md, Fig. 5
        # table against eta_B = 1/9): measured/expected = 0.9997, 1.0026, 1.0050 for
        # eta_B = 1/3, 1, 10/6 (1.033 at 40/6, gamma/omega = 0.07; without the Maxwell factor
        # 0.999, 0.996, 0.987, 0.81). Here: 0.980 (-2.0 %, the size of the small-scale fluid
        # error of the frequency, -1 %; not derived); tolerance 5 %.
        self.assertEqual(self.result_bulk.returncode, 0, self.result_bulk.stderr)
        low, high = summary(self.out), summary(self.out_bulk)

        def effective_bulk_viscosity(eta_b, omega):
            tau = 3 * eta_b / (2 * RHO_F * C_F**2)
            return eta_b / (1 + (omega * tau) ** 2)

        c_s = np.sqrt(6 * E / (5 * RHO_S))
        mode = spring_network_modes.breathing_mode(R, H, E, RHO_S)
        softening = mode["omega"] / (breathing_table(c_s / C_F)["vacuo_1"] * C_F / R)
        omega = breathing_table(softening * c_s / C_F)["filled_1"] * C_F / R
        slope = elastic_sphere_modes.bulk_damping_slope(omega, R, H, softening * c_s, RHO_S,
                                                        RHO_F, C_F)
        measured = high["damping_rate_measured"] - low["damping_rate_measured"]
        expected = slope * (
            effective_bulk_viscosity(BULK_VISCOSITY_HIGH, high["frequency_measured"])
            - effective_bulk_viscosity(BULK_VISCOSITY, low["frequency_measured"]))
        self.assertGreater(measured, 0)
        self.assertLess(abs(measured / expected - 1), 0.05, (measured, expected))
        # Both runs ring on the breathing branch; the viscous one only slightly higher (+0.5 %).
        self.assertEqual(high["frequency_analytic_branch"], 0)
        self.assertLess(abs(high["frequency_measured"] / low["frequency_measured"] - 1), 0.01)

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
