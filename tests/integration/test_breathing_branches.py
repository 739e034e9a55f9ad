"""Paper Fig. 6 at small scale: the filled shell's second breathing branch.

At c_s/c_f = 3.87 (E = 46.8, the paper's stiffest shell) the shell's own breathing frequency
(in vacuo, B23) lies next to the rigid cavity's (B30), and Eq. (B27) splits them into two
branches, an avoided crossing; the initial radial strain excites both (paper Fig. 6;
docs/validation.md, R = 50: amplitudes 0.13 and 0.35). Here R = 16, h = 6 (rho_s = 11.25,
rho_f = 1, eta = 1/6, eta_B = 1/9), 400 steps: 13 periods, one period of the beat between the
two branches (2 pi / 0.014 = 450 steps), needed to resolve them (the amplitudes measured are
0.115 and 0.134 at 400 steps, 0.113 and 0.111 at 300: which one dominates is not robust at this
scale, so the test does not ask).

Reference: B27 at the spring network's stiffness (as in test_breathing_filled.py): the network
is 4.34 % softer than the continuum at h = 6, c_s' = 0.9566 c_s. Measured: the lower mode
+3.2 %, the upper (dominant) -2.4 % off their branches; the splitting is 56 % of B27's
(R = 50: 90 %): near the crossing both branches move with the fluid's boundary error and the
shell's stiffness. The test allows 5 % per branch, which still puts the two modes on either
side of both uncoupled frequencies (B30 and the network's in-vacuo one, 0.1996 and 0.2010):
the coupling is there, a shell and a cavity ringing separately would give one mode near 0.2.
"""
import unittest

import numpy as np

import elastic_sphere_modes
import spring_network_modes
from lbmlsm_testing import SCENARIOS, lbmlsm, scratch, summary
from test_breathing_filled import C_F, H, R, RHO_F, RHO_S, breathing_table

E = 46.8  # c_s / c_f = 3.87


class SecondBranch(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("breathing-branches")
        cls.result = lbmlsm("run", f"{SCENARIOS}/breathing_filled.textproto", "--out", cls.out,
                            "--quiet", "--set", f"steps: 400 shell {{ middle_radius: {R} "
                                                f"thickness: {H} young_modulus: {E} }}")
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)

    def test_both_branches_ring_on_either_side_of_the_uncoupled_modes(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        s = summary(self.out)
        c_s = s["solid_sound_speed"]
        self.assertAlmostEqual(c_s / C_F, 3.87, delta=0.001)
        # The report's branches solve the boundary-value problem (independent check).
        branches = s["frequency_analytic_branches"]
        for omega in branches:
            self.assertLess(elastic_sphere_modes.boundary_residual(
                omega, R, H, c_s, RHO_S, RHO_F, C_F), 1e-9, omega)
        # The report pairs each branch with the nearest fitted mode: both carry the signal.
        for b in s["branches"]:
            self.assertGreater(b["amplitude"], 0.05, s["branches"])
        self.assertNotEqual(s["branches"][0]["measured"], s["branches"][1]["measured"])
        # The reference at the network's stiffness.
        mode = spring_network_modes.breathing_mode(R, H, E, RHO_S)
        self.assertLess(mode["converged"], 1e-8)
        softening = mode["omega"] / (breathing_table(c_s / C_F)["vacuo_1"] * C_F / R)
        network = breathing_table(softening * c_s / C_F)
        lower, upper = network["filled_1"] * C_F / R, network["filled_2"] * C_F / R
        vacuo = mode["omega"]
        cavity = network["rigid_cavity_1"] * C_F / R  # j1(omega b / c_f) = 0, b = R - h/2
        modes = sorted((m for m in s["frequency_fit"]["modes"] if m["amplitude"] > 0.05),
                       key=lambda m: m["angular_frequency"])
        self.assertEqual(len(modes), 2, s["frequency_fit"]["modes"])  # amplitudes 0.12, 0.13
        self.assertLess(abs(modes[0]["angular_frequency"] / lower - 1), 0.05, (modes, lower))
        self.assertLess(abs(modes[1]["angular_frequency"] / upper - 1), 0.05, (modes, upper))
        for uncoupled in (vacuo, cavity):
            self.assertLess(modes[0]["angular_frequency"], uncoupled)
            self.assertGreater(modes[1]["angular_frequency"], uncoupled)


if __name__ == "__main__":
    unittest.main()
