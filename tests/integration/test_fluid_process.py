"""The fluid process inside the real process set-up, driven by the prescribed-motion solid.

1. Rigid cavity (paper Eq. B30): fluid at rest inside a shell held fixed (R = 12, h = 4),
   started from a small radial density perturbation, rings at the lowest root of
   j1(omega b / c_f) = 0. The cavity the lattice resolves is the union of the fluid nodes' unit
   cells (link bounce-back puts the wall on the cell faces), so b is the radius of the sphere of
   that volume (b = 9.96 here).
   Frequency: the staircase's deviation from that sphere leaves an error falling like 1/b^2:
   b^2 x (relative error) = -0.73, -0.63, -0.59 at b = 10, 22, 45 (docs/validation.md, "Rigid
   cavity"). The test requires it in (-0.80, -0.50), i.e. -0.50 % .. -0.81 % here (measured
   -0.74 %); a 1 % error in c_f^2 moves omega by 0.5 %.
   Damping: the mode decays faster than the bulk sound absorption (4 eta/3 + eta_B) k^2 / (2 rho)
   by a wall loss that falls like 1/b: b x excess = 176, 145, 140 (in %) at b = 10, 22, 45. That
   loss is a shear-flow loss along the staircase and does not depend on eta_B, so a second run at
   eta_B = 0.06 must add exactly 0.04 k^2 / (2 rho) to the damping rate (measured: 0.9995 of it).
2. Prescribed radial oscillation: fluid nodes are created and destroyed as the wall moves; the
   fluid's mass, its mean density times the cavity's volume, stays constant to 0.8 %.
"""
import subprocess
import unittest

import numpy as np

from lbmlsm_testing import BUILD, SCENARIOS, lbmlsm, observables, scratch, summary

ETA = 0.02


def cavity_args(bulk_viscosity):
    return ["--set", "steps: 600 shell { middle_radius: 12 thickness: 4 } "
                     f"fluid {{ shear_viscosity: {ETA} bulk_viscosity: {bulk_viscosity} }}"]


class RigidCavity(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("cavity")
        cls.result = lbmlsm("run", f"{SCENARIOS}/rigid_cavity.textproto", "--out", cls.out,
                            "--quiet", *cavity_args(0.02))
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)
        cls.out_bulk = scratch("cavity-bulk")
        cls.result_bulk = lbmlsm("run", f"{SCENARIOS}/rigid_cavity.textproto", "--out",
                                 cls.out_bulk, "--quiet", *cavity_args(0.06))
        if cls.result_bulk.returncode != 0:
            print(cls.result_bulk.stdout, cls.result_bulk.stderr)

    def test_both_processes_ran(self):
        for result, out in ((self.result, self.out), (self.result_bulk, self.out_bulk)):
            self.assertEqual(result.returncode, 0, result.stderr)
            s = summary(out)
            self.assertEqual(s["processes"], ["prescribed_solid", "fluid_solver"])
            self.assertEqual(s["status"], "completed")

    def test_frequency_matches_b30(self):
        c = summary(self.out)["rigid_cavity"]
        b = c["effective_radius_volume"]
        self.assertAlmostEqual(b, 9.96, delta=0.01)
        self.assertGreater(b * b * c["relative_error"], -0.80,
                           f"measured {c['frequency_measured']}, B30 {c['frequency_analytic']}")
        self.assertLess(b * b * c["relative_error"], -0.50,
                        f"measured {c['frequency_measured']}, B30 {c['frequency_analytic']}")

    def test_reported_mode_is_the_dominant_one(self):
        # Frequency and damping rate come from one mode: the oscillating one of largest amplitude.
        for out in (self.out, self.out_bulk):
            c = summary(out)["rigid_cavity"]
            oscillating = [m for m in c["modes"] if m["angular_frequency"] > 0]
            dominant = max(oscillating, key=lambda m: m["amplitude"])
            self.assertEqual(c["frequency_measured"], dominant["angular_frequency"])
            self.assertEqual(c["damping_rate_measured"], dominant["damping_rate"])
            # The initial perturbation 1e-3 j0(k r) is the mode: its amplitude at the centre
            # (measured 0.9980e-3, 0.9989e-3).
            self.assertAlmostEqual(dominant["amplitude"], 1e-3, delta=2e-5)

    def test_damping_matches_sound_absorption(self):
        c = summary(self.out)["rigid_cavity"]
        b = c["effective_radius_volume"]
        excess = c["damping_rate_measured"] / c["damping_rate_analytic"] - 1
        # The wall loss: b x excess = 1.40 .. 1.76 over b = 10 .. 45 (docs/validation.md);
        # allowed 1.3 .. 2.0, i.e. +13 % .. +20 % here (measured +17.7 %).
        self.assertGreater(b * excess, 1.3, c)
        self.assertLess(b * excess, 2.0, c)

    def test_damping_rises_with_bulk_viscosity_as_sound_absorption(self):
        # Gamma = (4 eta/3 + eta_B) k^2 / (2 rho) + wall loss (independent of eta_B): the two
        # runs differ by (0.06 - 0.02) k^2 / (2 rho) = 4.0705e-3 exactly. Measured: 4.0683e-3
        # (0.99947 of it); tolerance 0.3 %, 6x the measured 5.3e-4. A 1 %
        # error in eta_B fails it, and so does one in lambda_B (it moves eta_B by 6.6 % at 0.02,
        # 2.8 % at 0.06, eta_B = -rho c_f^2 (2 / (3 lambda_B) + 1/3), and the difference by
        # 1.0 %: measured 1.02 %).
        low, high = summary(self.out)["rigid_cavity"], summary(self.out_bulk)["rigid_cavity"]
        measured = high["damping_rate_measured"] - low["damping_rate_measured"]
        expected = high["damping_rate_analytic"] - low["damping_rate_analytic"]
        k = low["frequency_analytic"] / (1 / np.sqrt(3))
        self.assertAlmostEqual(expected, (0.06 - 0.02) * k * k / 2, delta=1e-12)
        self.assertLess(abs(measured / expected - 1), 3e-3, (measured, expected))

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
        # Fluid mass. The node set's mass swings by 18 % (whole layers of 930 nodes are
        # destroyed and re-created) and the moving bounce-back exchanges mass with the
        # not-yet-converted cells, but the fluid's mass, mean density x cavity volume, is
        # conserved: the wall at s(t) = 1 + 0.02 sin(0.05 t) encloses s^3 times the initial
        # volume (the initial nodes' cells). Measured: within 0.77 % of M(0), the remainder
        # oscillating with the wall (the density is not uniform in the moving cavity). The
        # test allows 1.5 %: a lost or doubled layer would be 20 %.
        mass, nodes, time = o["fluid_mass"], o["fluid_nodes"], o["time"]
        self.assertAlmostEqual(mass[0], nodes[0], delta=1e-9 * nodes[0])  # rho_0 = 1 everywhere
        s = 1 + 0.02 * np.sin(0.05 * time)
        fluid_mass = mass / nodes * nodes[0] * s**3
        self.assertLess(np.max(np.abs(fluid_mass / mass[0] - 1)), 0.015)
        self.assertGreater(np.max(np.abs(mass / mass[0] - 1)), 0.1)  # the layers do come and go


class MomentumBalance(unittest.TestCase):
    """A translating shell drags the fluid: nodes are created behind it and destroyed ahead.
    Each step the fluid's momentum change equals the momentum it received from the walls (minus
    the force it put on the solid, Eqs. 14-16) plus the momentum of the created nodes minus that
    of the destroyed ones, to round-off: the coupling neither makes nor loses momentum."""

    def test_force_on_solid_balances_fluid_momentum_change(self):
        out = scratch("translation")
        r = lbmlsm("run", f"{SCENARIOS}/prescribed_oscillation.textproto", "--out", out, "--quiet",
                   "--set", "steps: 200 shell { middle_radius: 12 thickness: 4 prescribed { "
                            "kind: TRANSLATION velocity { x: 0.01 } } } "
                            # At rest while the shell moves (by default the fluid starts with
                            # the shell, an exact steady state with no force).
                            "fluid { initial_velocity { x: 0 } }")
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


class VerletSkin(unittest.TestCase):
    """fluid_solver --verlet-skin changes the work of the Eq. (13)/(16) lists, never the results:
    a translating shell (lists rebuilt, links created and destroyed) gives the same bits for
    skins 1 (default) and 3, and a skin out of range is refused before the run."""

    def test_the_skin_changes_no_bit_of_a_translating_run(self):
        scene = ("steps: 120 shell { middle_radius: 12 thickness: 4 prescribed { "
                 "kind: TRANSLATION velocity { x: 0.02 } } } fluid { initial_velocity { x: 0 } }")
        runs = {}
        for skin in ("1", "3"):
            out = scratch(f"skin{skin}")
            r = lbmlsm("run", f"{SCENARIOS}/prescribed_oscillation.textproto", "--out", out,
                       "--quiet", "--set", scene, "--fluid-command",
                       f"{BUILD}/bin/fluid_solver --verlet-skin {skin}")
            self.assertEqual(r.returncode, 0, r.stderr)
            # The option reached the lists (the plan names the skin the fluid used).
            self.assertIn(f"Verlet skin {skin}", summary(out)["plan"]["fluid_solver"]["description"])
            runs[skin] = observables(out)
        a, b = runs["1"], runs["3"]
        self.assertGreater(int(np.sum(a["created_nodes"])), 0)  # the geometry did change
        self.assertGreater(int(np.sum(a["destroyed_nodes"])), 0)
        self.assertEqual(sorted(a), sorted(b))
        for name in a:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)

    def test_a_skin_out_of_range_is_refused(self):
        r = subprocess.run([f"{BUILD}/bin/fluid_solver", "--coupler", "ipc:///nonexistent/x",
                            "--verlet-skin", "-1"], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("--verlet-skin -1: must be a number in (0, 10]", r.stderr)


if __name__ == "__main__":
    unittest.main()
