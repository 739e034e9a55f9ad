"""The in-vacuo breathing mode through the real processes (coupler + solid_solver), E = 67.5,
rho_s = 11.25, initial radial strain 1e-3, at three shells: R = 20 with h = 6 and h = 10 (the
h dependence of paper Fig. 3) and the thick shell R = h = 10 (where Eq. B23 and Lamb's B25
differ by 3.3 %).

Four separate claims, each against its own reference:
0. The report's analytic frequencies (B23, both branches) solve the boundary-value problem of
   the thick shell (elastic_sphere_modes.py, independent numpy code), and Lamb's is Eq. (B25).
1. The run rings at the breathing frequency of its own spring network: the linear normal mode
   computed independently (spring_network_modes.py, Lanczos in numpy from the model's
   definition k = 2E/5, M = rho_s), shifted by velocity Verlet's known phase error. This holds
   the solid's dynamics (k, M, the substep count, the coupling loop, the estimator) to 1e-5.
2. The network is softer than the continuum, Eq. (B23), by the surface-node deficit of
   docs/validation.md (Fig. 3): the error falls like 1/h, h x error ~ -24 % at R = 20 and 50.
3. At h/R = 1 the measured frequency lies above Lamb's thin-shell value and nearer to B23:
   the simulation follows the thick-shell theory, not the thin-shell one.
"""
import unittest

import numpy as np

import elastic_sphere_modes
import spring_network_modes
from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary

YOUNG_MODULUS, DENSITY, STRAIN = 67.5, 11.25, 0.001
# (R, h, steps): >= 9 periods each (period 2 pi / omega = 32, 32, 15 steps).
SHELLS = {"h6": (20, 6, 800), "h10": (20, 10, 300), "thick": (10, 10, 300)}


def run(name, radius, thickness, steps):
    out = scratch(f"breathing-vacuo-{name}")
    result = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--out", out, "--quiet",
                    "--set", f"steps: {steps} shell {{ middle_radius: {radius} "
                             f"thickness: {thickness} initial_radial_strain: {STRAIN} }}")
    if result.returncode != 0:
        print(result.stdout, result.stderr)
    return out, result


class BreathingVacuo(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.runs = {name: run(name, *shell) for name, shell in SHELLS.items()}
        cls.out, cls.result = cls.runs["h6"]

    def summary_of(self, name):
        out, result = self.runs[name]
        self.assertEqual(result.returncode, 0, result.stderr)
        return summary(out)

    def test_run_succeeds_with_only_the_solid_process(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        s = summary(self.out)
        self.assertEqual(s["status"], "completed")
        self.assertEqual(s["processes"], ["solid_solver"])  # in vacuo: no fluid process
        self.assertEqual(s["steps"], 800)
        self.assertIn("breathing frequency: measured omega", self.result.stdout)

    def test_rings_on_the_lowest_branch(self):
        # The nearest-branch match of the report must be branch 0 (the breathing mode, not the
        # thickness mode at ~7x the frequency) and the dominant mode must carry the signal.
        for name in SHELLS:
            with self.subTest(name):
                s = self.summary_of(name)
                self.assertEqual(s["frequency_analytic_equation"], "B23")
                self.assertEqual(s["frequency_analytic_branch"], 0)
                self.assertEqual(s["relative_error_lowest_branch"], s["relative_error"])
                branches = s["frequency_analytic_branches"]
                self.assertGreater(branches[1], 2 * branches[0])
                # The error against branch 0 is the surface deficit (a few %), not the >= 58 %
                # a run ringing near branch 1 would show.
                self.assertLess(abs(s["relative_error_lowest_branch"]), 0.06)
                modes = s["frequency_fit"]["modes"]
                dominant = max((m for m in modes if m["angular_frequency"] > 0),
                               key=lambda m: m["amplitude"])
                self.assertEqual(dominant["angular_frequency"], s["frequency_measured"])
                # It carries the initial displacement, strain x the mean node radius, but for
                # the ~2 % in the thickness and surface modes (measured 1.4 - 2.0 %).
                sites = spring_network_modes.shell_sites(*SHELLS[name][:2])
                initial = STRAIN * np.linalg.norm(sites, axis=1).mean()
                self.assertAlmostEqual(dominant["amplitude"], initial, delta=0.05 * initial)

    def test_analytic_branches_solve_the_boundary_value_problem(self):
        # The report's B23 roots against the boundary conditions themselves (independent numpy
        # code, elastic_sphere_modes.py): residual <= 2e-11 at a root, >= 5e-3 1 % off.
        c_s = np.sqrt(6 * YOUNG_MODULUS / (5 * DENSITY))
        for name, (radius, thickness, _) in SHELLS.items():
            with self.subTest(name):
                s = self.summary_of(name)
                self.assertAlmostEqual(s["solid_sound_speed"], c_s, delta=1e-12)
                for omega in s["frequency_analytic_branches"]:
                    self.assertLess(elastic_sphere_modes.boundary_residual(
                        omega, radius, thickness, c_s, DENSITY), 1e-9, omega)
                # Lamb's Eq. (B25): omega_0 = sqrt(2E / (rho_s (1 - nu))) / R, nu = 1/4.
                self.assertAlmostEqual(s["lamb_frequency"] * radius,
                                       np.sqrt(2 * YOUNG_MODULUS / (0.75 * DENSITY)), delta=1e-12)

    def test_frequency_is_the_spring_networks_normal_mode(self):
        for name, (radius, thickness, _) in SHELLS.items():
            with self.subTest(name):
                s = self.summary_of(name)
                plan = s["plan"]["solid_solver"]
                mode = spring_network_modes.breathing_mode(radius, thickness, YOUNG_MODULUS,
                                                           DENSITY)
                self.assertEqual(plan["node_count"], mode["nodes"])
                self.assertLess(mode["converged"], 1e-8)  # Lanczos: omega(100) vs omega(90)
                self.assertGreater(mode["weight"], 0.9)
                dt = plan["time_step"]
                self.assertEqual(dt * plan["substeps"], 1.0)
                expected = spring_network_modes.verlet_frequency(mode["omega"], dt)
                # Tolerance 1e-5: measured -1.0e-6 (h6), -3e-7 (h10), -7e-7 (thick). What is
                # left is the springs' geometric nonlinearity, a shift ~ strain^2 (-9.8e-5 at
                # strain 1e-2, -1.0e-6 at 1e-3). Verlet's own shift, (omega dt)^2 / 24 =
                # 1e-4 .. 4e-4 here, is in `expected`. A 1 % error in k or M moves omega 0.5 %.
                self.assertLess(abs(s["frequency_measured"] / expected - 1), 1e-5,
                                f"measured {s['frequency_measured']}, network {expected}")

    def test_surface_deficit_falls_like_one_over_h(self):
        # docs/validation.md (Fig. 3): the surface nodes lack springs; their share, and with it
        # the softening, falls like 1/h: the spring deficit is 0.64/h .. 0.66/h for h = 2 .. 10
        # (R = 20 and 50), and h x (error against B23) is -24.5, -25.0, -24.6 % at h = 6, 8, 10
        # for R = 50 and -23.4, -23.8, -22.8 % at R = 20 (spring_network_modes.breathing_mode).
        # The test requires h x error = -24 % +- 3 % at h = 6 and 10 (the R = 50 values and the
        # law's 11 % spread down to h = 4 bound the next-order terms; measured -23.4 %, -22.7 %)
        # and the two products to agree to 10 % (measured 3.4 %). A 1 % error in B23's root
        # moves h x error by 6 points (h = 6) and 10 points (h = 10).
        product = {}
        for name in ("h6", "h10"):
            s = self.summary_of(name)
            thickness = SHELLS[name][1]
            self.assertLess(s["relative_error"], 0)  # the lattice shell is always softer
            product[name] = thickness * s["relative_error"]
            self.assertGreater(product[name], -0.27, s["frequency_measured"])
            self.assertLess(product[name], -0.21, s["frequency_measured"])
            self.assertAlmostEqual(spring_network_modes.spring_deficit(20, thickness) * thickness,
                                   0.64, delta=0.03)
        self.assertLess(abs(product["h10"] / product["h6"] - 1), 0.10, product)
        # So the error shrinks with h: -3.9 % at h = 6, -2.3 % at h = 10.
        self.assertLess(abs(self.summary_of("h10")["relative_error"]),
                        abs(self.summary_of("h6")["relative_error"]))

    def test_thick_shell_follows_b23_not_lamb(self):
        # R = h = 10: B23 is 3.3 % above Lamb's B25. Softened by the surface deficit, the
        # simulation is 1.4 % below B23 and still 1.9 % above Lamb: nearer to B23.
        s = self.summary_of("thick")
        measured, b23, lamb = s["frequency_measured"], s["frequency_analytic"], s["lamb_frequency"]
        self.assertGreater(b23 / lamb - 1, 0.03)
        self.assertGreater(measured, lamb)
        self.assertLess(abs(measured - b23), abs(measured - lamb))

    def test_observables_are_complete_and_conserve_energy(self):
        o = observables(self.out)
        self.assertEqual(len(o["step"]), 801)  # step 0 .. 800
        np.testing.assert_array_equal(o["step"], np.arange(801))
        energy = o["solid_energy"]
        # Velocity Verlet conserves a shadow energy: the energy sampled at whole steps fluctuates
        # (by up to ~(omega*dt)^2/4 of the energy in the fastest modes; the uniform initial strain
        # puts a little energy there: 1.8 % measured at omega_max*dt = 1.35 with 4 substeps, 3.2 %
        # at 1.77 with the 3 of the automatic rule omega_max*dt <= 1.8, the (omega*dt)^2 scaling;
        # the bound 4 % leaves 25 % for that estimate) but must not drift.
        quarter = len(energy) // 4
        drift = (energy[-quarter:].mean() - energy[:quarter].mean()) / energy[0]
        self.assertLess(abs(drift), 1e-3)
        self.assertLess(np.max(np.abs(energy - energy[0])) / energy[0], 0.04)
        # A breathing mode moves no centre of mass.
        self.assertLess(np.max(np.abs(o["center_of_mass"])), 1e-9)
        self.assertLess(np.max(np.abs(o["mean_velocity"])), 1e-12)
        # Initial radial strain 1e-3 of R = 20: the displacement starts near +0.02 (b..a mean).
        self.assertAlmostEqual(o["mean_radial_displacement"][0], STRAIN * 20, delta=0.001)


if __name__ == "__main__":
    unittest.main()
