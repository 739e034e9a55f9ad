"""The fluid process inside the real process set-up, driven by the prescribed-motion solid.

1. Rigid cavity (paper Eq. B30): fluid at rest inside a shell held fixed, started from a small
   radial density perturbation, rings at the lowest root of j1(omega b / c_f) = 0. The cavity the
   lattice resolves is the union of the fluid nodes' unit cells (link bounce-back puts the wall on
   the cell faces), so b is the radius of the sphere of that volume; the staircase deviates from
   that sphere by at most half a cell, so we allow 1 % (measured: -0.74 % at b = 10, -0.13 % at
   b = 22).
   The damping exceeds the bulk sound absorption (4 eta/3 + eta_B) k^2 / (2 rho) because the
   staircase wall is not normal to the radial motion everywhere and adds viscous boundary-layer
   losses that scale like 1/b: measured +17.7 % at b = 10 and +6.6 % at b = 22. The test bounds
   the excess to (0, 25 %) at b = 10.
2. Prescribed radial oscillation: fluid nodes are created and destroyed as the wall moves; the
   fluid mass stays bounded and the run completes with both processes.
"""
import unittest

import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary

CAVITY = ["--set", "steps: 600 shell { middle_radius: 12 thickness: 4 } "
                   "fluid { shear_viscosity: 0.02 bulk_viscosity: 0.02 }"]


class RigidCavity(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("cavity")
        cls.result = lbmlsm("run", f"{SCENARIOS}/rigid_cavity.textproto", "--out", cls.out,
                            "--quiet", *CAVITY)
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)

    def test_both_processes_ran(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        s = summary(self.out)
        self.assertEqual(s["processes"], ["prescribed_solid", "fluid_solver"])
        self.assertEqual(s["status"], "completed")

    def test_frequency_matches_b30(self):
        c = summary(self.out)["rigid_cavity"]
        self.assertLess(abs(c["relative_error"]), 0.01,
                        f"measured {c['frequency_measured']}, B30 {c['frequency_analytic']} "
                        f"(b = {c['effective_radius_volume']})")

    def test_damping_matches_sound_absorption(self):
        c = summary(self.out)["rigid_cavity"]
        excess = c["damping_rate_measured"] / c["damping_rate_analytic"] - 1
        self.assertGreater(excess, 0.0, c)
        self.assertLess(excess, 0.25, c)

    def test_mass_is_conserved_in_a_fixed_cavity(self):
        o = observables(self.out)
        mass = o["fluid_mass"]
        # No node is created or destroyed and bounce-back at a wall at rest conserves mass.
        self.assertEqual(int(np.sum(o["created_nodes"])), 0)
        self.assertEqual(int(np.sum(o["destroyed_nodes"])), 0)
        self.assertLess(np.max(np.abs(mass - mass[0])) / mass[0], 1e-12)


class PrescribedOscillation(unittest.TestCase):
    def test_nodes_are_created_and_destroyed(self):
        out = scratch("oscillation")
        r = lbmlsm("run", f"{SCENARIOS}/prescribed_oscillation.textproto", "--out", out, "--quiet",
                   "--set", "steps: 300 shell { middle_radius: 12 thickness: 4 }")
        self.assertEqual(r.returncode, 0, r.stderr)
        o = observables(out)
        self.assertGreater(int(np.sum(o["created_nodes"])), 0)
        self.assertGreater(int(np.sum(o["destroyed_nodes"])), 0)
        # The wall pushes the fluid radially; the node set and the motion have cubic symmetry,
        # so the net force on the shell cancels up to round-off.
        force = o["force_on_solid"]
        self.assertLess(np.max(np.abs(force)), 1e-8)


class MomentumBalance(unittest.TestCase):
    """A translating shell drags the fluid: nodes are created behind it and destroyed ahead.
    Each step the fluid's momentum change equals the momentum it received from the walls (minus
    the force it put on the solid, Eqs. 14-16) plus the momentum of the created nodes minus that
    of the destroyed ones, to round-off: the coupling neither makes nor loses momentum."""

    def test_force_on_solid_balances_fluid_momentum_change(self):
        out = scratch("translation")
        r = lbmlsm("run", f"{SCENARIOS}/prescribed_oscillation.textproto", "--out", out, "--quiet",
                   "--set", "steps: 200 shell { middle_radius: 12 thickness: 4 prescribed { "
                            "kind: TRANSLATION velocity { x: 0.01 } } }")
        self.assertEqual(r.returncode, 0, r.stderr)
        o = observables(out)
        self.assertGreater(int(np.sum(o["created_nodes"])), 0)
        self.assertGreater(int(np.sum(o["destroyed_nodes"])), 0)
        p = o["fluid_momentum"]
        dp = p[1:] - p[:-1]
        expected = (-o["force_on_solid"][1:] + o["created_momentum"][1:]
                    - o["destroyed_momentum"][1:])
        scale = np.max(np.abs(o["force_on_solid"][1:]))
        self.assertGreater(scale, 1e-4)  # the shell really pushes the fluid
        np.testing.assert_allclose(dp, expected, rtol=0, atol=1e-9 * scale)
        # The fluid is dragged along +x.
        self.assertGreater(p[-1, 0], 0)


if __name__ == "__main__":
    unittest.main()
