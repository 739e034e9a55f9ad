"""The lightest shell, rho_s/rho_f = 0.1 (coupling.wall_velocity; docs/stability.md "Light
shells", docs/validation.md "Light shells").

At R = 8, h = 3 (E = 25/16: the paper's filled shell made 112.5x lighter) implicit coupling alone
does not help: IQN-ILS converges every step (tolerance 1e-3, ~6 iterations) and the run is still
stopped by the wall-speed guard (at step 45). The converged step is unstable: the
fluid's damping of the wall (the -2 rho_0 a_i e_i.u_b / c_s^2 of Eqs. 12 and 14) is evaluated at
the end-of-step velocity v(t+1) while its force is held constant over the step, so on a mode of
frequency omega its work over the step is -c V^2 sin(omega dt)/omega, positive for
pi < omega dt < 2 pi; the shell's lattice modes reach omega_max = 8.35 here (solid_solver
--check). With the step-mean wall velocity (x(t+1) - x(t))/dt the same term's work is
-c |dx|^2/dt <= 0, and the run is stable.

The physics check: the breathing frequency against Eq. (B27) at that density (the report's
continuum root, 0.33522, from build/bin/breathing_table). Tolerance 5 %, as for rho_s/rho_f =
0.25 in test_implicit_coupling.py (at R = 12 this shell is +2.3 % off, docs/validation.md). The
neighbouring modes are far outside the band: the rigid cavity (B30) at 0.399 and the empty
shell (B23) at 0.814. The solid's energy must fall (the fluid takes it): the unstable run more
than doubles it. Refusals: the prescribed solids do not implement the
field, and a scene without a fluid has no wall velocity to choose.
"""
import unittest

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary

FILLED = f"{SCENARIOS}/breathing_filled.textproto"
CAVITY = f"{SCENARIOS}/rigid_cavity.textproto"
VACUO = f"{SCENARIOS}/breathing_vacuo.textproto"
LIGHTEST = "shell { middle_radius: 8 thickness: 3 density: 0.1 }"
STEPS = 120
ANALYTIC_B27 = 0.3352175093704  # Eq. (B27) at R = 8, h = 3, rho_s = 0.1 (breathing_table)
IQN_END = "coupling { implicit { acceleration: IQN_ILS tolerance: 1e-3 } }"
IQN_MEAN = "coupling { wall_velocity: STEP_MEAN implicit { acceleration: IQN_ILS tolerance: 1e-3 } }"


def run(name, *fragments):
    out = scratch(name)
    args = ["run", FILLED, "--out", out, "--quiet", "--threads", "1"]
    for f in fragments:
        args += ["--set", f]
    return lbmlsm(*args), out


class LightestShell(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.end_of_step = run("lightest-end", f"steps: {STEPS}", LIGHTEST, IQN_END)
        cls.step_mean = run("lightest-mean", f"steps: {STEPS}", LIGHTEST, IQN_MEAN)

    def test_converged_end_of_step_coupling_is_still_unstable(self):
        r, out = self.end_of_step
        self.assertNotEqual(r.returncode, 0)
        s = summary(out)
        self.assertEqual(s["status"], "failed")
        self.assertLess(s["steps"], STEPS)  # measured: step 45 (step 10 at R = 12)
        self.assertIn("solid guard: wall speed", s["error"])
        # Every step before the stop converged: the instability is the scheme's, not the
        # iteration's.
        ic = s["implicit_coupling"]
        self.assertEqual(ic["unconverged_steps"], 0, ic)
        self.assertLessEqual(ic["max_converged_residual"], 1e-3)
        e = observables(out)["solid_energy"]
        self.assertGreater(e[-1], 2 * e[0])

    def test_step_mean_wall_velocity_is_stable_and_rings_at_b27(self):
        r, out = self.step_mean
        self.assertEqual(r.returncode, 0, r.stderr)
        s = summary(out)
        self.assertEqual(s["steps"], STEPS)
        ic = s["implicit_coupling"]
        self.assertEqual(ic["unconverged_steps"], 0, r.stderr)
        self.assertGreaterEqual(ic["mean_iterations"], 2)  # it did iterate
        self.assertLess(ic["mean_iterations"], 8.0, ic)  # measured: see docs/validation.md
        self.assertEqual(s["frequency_analytic_equation"], "B27")
        self.assertAlmostEqual(s["frequency_analytic"], ANALYTIC_B27, delta=1e-9)
        # Both B27 branches ring; measured: the lowest 0.3466 (+3.4 %), the second (the largest
        # amplitude, damped at 0.17 per step) 0.5704 against 0.5842 (-2.4 %).
        lowest = s["branches"][0]
        self.assertAlmostEqual(lowest["analytic"], ANALYTIC_B27, delta=1e-9)
        self.assertLess(abs(lowest["relative_error"]), 0.05, lowest)
        self.assertLess(abs(s["relative_error"]), 0.05, s["frequency_measured"])
        e = observables(out)["solid_energy"]
        self.assertLess(e[-1], 0.5 * e[0])


class Refusals(unittest.TestCase):
    def test_a_prescribed_solid_cannot_report_the_step_mean_velocity(self):
        r = lbmlsm("check", CAVITY, "--set", "steps: 5 shell { middle_radius: 8 thickness: 3 }",
                   "--set", "coupling { wall_velocity: STEP_MEAN }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("coupling.wall_velocity, which prescribed_solid does not implement", r.stderr)
        self.assertIn("wall_velocity_step_mean", r.stderr)
        r = lbmlsm("check", FILLED, "--set", "steps: 5 shell { middle_radius: 8 thickness: 3 }",
                   "--set", "coupling { wall_velocity: STEP_MEAN }")
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_without_a_fluid_there_is_no_wall_velocity_to_choose(self):
        r = lbmlsm("check", VACUO, "--set", "steps: 5 shell { middle_radius: 8 thickness: 3 }",
                   "--set", "coupling { wall_velocity: STEP_MEAN }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("coupling.wall_velocity = STEP_MEAN: allowed END_OF_STEP without a fluid block",
                      r.stderr)


if __name__ == "__main__":
    unittest.main()
