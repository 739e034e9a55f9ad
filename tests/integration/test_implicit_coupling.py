"""Implicit coupling (coupling.implicit; docs/protocol.md "Sub-iterations", docs/stability.md)
through the real processes.

A light shell, rho_s/rho_f = 0.25 at R = 8, h = 3 (E = 25/16: the paper's filled shell made 45x
lighter), is in the added-mass regime: the paper's explicit scheme stops at step 12 (the
wall-speed guard, Mach 0.42). With sub-iterations it runs stable under both IQN-ILS and Aitken.

The physics check: the breathing frequency against Eq. (B27) at that density (the report's
continuum root, 0.3259). Tolerance 5 %: what the filled-shell tests at R = 16 allow on the
breathing branch (test_breathing_filled: 6 %, test_breathing_branches: 5 % per branch); measured
+2.2 % here (the fluid's boundary error is larger for a light shell, whose mode is mostly the
cavity's: omega ~ c_f / b). The test can fail: the neighbouring modes are far outside the band
(the rigid cavity, B30, at 0.399; the empty shell, B23, at 0.515), and a run with an unconverged
or wrongly restored step would not be stable for 120 steps at all. The two accelerations must
converge to the same fixed point: their frequencies agree to 0.1 % (measured 0.03 %; the
tolerance 1e-3 on the forces bounds how far apart two accepted iterates can be).

The mechanics, each bit for bit: max_iterations 1 is the explicit scheme exactly (the
snapshot machinery changes nothing); 1 and 2 OpenMP threads give the same implicit run; a
restart from a checkpoint of an implicit run continues it exactly (the participants restore
their snapshots, the coupler its acceleration state). Refusals: a participant without the
"implicit_coupling" capability (the prescribed solids), --record, non-convergence with
stop_unconverged.
"""
import os
import unittest

import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary

FILLED = f"{SCENARIOS}/breathing_filled.textproto"
CAVITY = f"{SCENARIOS}/rigid_cavity.textproto"
LIGHT = "shell { middle_radius: 8 thickness: 3 density: 0.25 }"
STEPS = 120
IQN = "coupling { implicit { acceleration: IQN_ILS tolerance: 1e-3 } }"
AITKEN = "coupling { implicit { acceleration: AITKEN tolerance: 1e-3 } }"


def run(name, *fragments, extra=()):
    out = scratch(name)
    args = ["run", FILLED, "--out", out, "--quiet", "--threads", "1"]
    for f in fragments:
        args += ["--set", f]
    return lbmlsm(*args, *extra), out


def same_rows(test, a, b, rows=slice(None)):
    test.assertEqual(sorted(a), sorted(b))
    for key in a:
        test.assertTrue(a[key][rows].tobytes() == b[key][rows].tobytes(),
                        f"observable {key} differs: max |diff| = {np.nanmax(np.abs(a[key][rows] - b[key][rows]))}")


class LightShell(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.explicit = run("light-explicit", f"steps: {STEPS}", LIGHT)
        cls.iqn = run("light-iqn", f"steps: {STEPS}", LIGHT, IQN)
        cls.aitken = run("light-aitken", f"steps: {STEPS}", LIGHT, AITKEN)

    def test_explicit_scheme_stops_with_the_added_mass_instability(self):
        r, out = self.explicit
        self.assertNotEqual(r.returncode, 0)
        s = summary(out)
        self.assertEqual(s["status"], "failed")
        self.assertLess(s["steps"], 20)  # measured: step 12
        self.assertIn("solid guard: wall speed", s["error"])
        self.assertIn("added-mass instability", s["error"])

    def check_stable(self, result, name, max_mean_iterations):
        r, out = result
        self.assertEqual(r.returncode, 0, r.stderr)
        s = summary(out)
        self.assertEqual(s["steps"], STEPS)
        ic = s["implicit_coupling"]
        self.assertEqual(ic["acceleration"], name)
        self.assertEqual(ic["steps"], STEPS)
        self.assertEqual(ic["unconverged_steps"], 0, r.stderr)
        self.assertLessEqual(ic["max_converged_residual"], 1e-3)
        self.assertGreaterEqual(ic["mean_iterations"], 2)  # it did iterate
        self.assertLess(ic["mean_iterations"], max_mean_iterations, ic)
        self.assertEqual(sum(ic["steps_by_iterations"].values()), STEPS)
        self.assertEqual(s["frequency_analytic_equation"], "B27")
        self.assertAlmostEqual(s["frequency_analytic"], 0.3259058571, delta=1e-9)
        self.assertLess(abs(s["relative_error"]), 0.05, s["frequency_measured"])
        return s

    def test_iqn_ils_is_stable_and_rings_at_b27(self):
        # Measured: 4.9 iterations per step (4 or 5).
        self.check_stable(self.iqn, "IQN_ILS", 6.0)

    def test_aitken_is_stable_and_rings_at_b27(self):
        # Measured: 5.7 iterations per step (4 to 7).
        self.check_stable(self.aitken, "AITKEN", 7.0)

    def test_both_accelerations_find_the_same_solution(self):
        a, b = summary(self.iqn[1]), summary(self.aitken[1])
        self.assertAlmostEqual(a["frequency_measured"] / b["frequency_measured"], 1.0, delta=1e-3)


class Mechanics(unittest.TestCase):
    def test_one_iteration_is_the_explicit_scheme_bit_for_bit(self):
        # The paper's filled shell (stable explicitly), 30 steps: with max_iterations 1 the only
        # iteration gets the previous step's fluid forces, exactly the explicit scheme; every step
        # is reported unconverged (its residual is measured, never silent).
        base = "steps: 30 shell { middle_radius: 8 thickness: 3 }"
        r1, explicit = run("one-explicit", base)
        r2, implicit = run("one-implicit", base, "coupling { implicit { max_iterations: 1 } }")
        self.assertEqual(r1.returncode, 0, r1.stderr)
        self.assertEqual(r2.returncode, 0, r2.stderr)
        same_rows(self, observables(explicit), observables(implicit))
        ic = summary(implicit)["implicit_coupling"]
        self.assertEqual(ic["iterations"], 30)
        self.assertEqual(ic["unconverged_steps"], 30)
        self.assertEqual(r2.stderr.count("not converged after 1 iterations"), 30)

    def test_thread_count_does_not_change_an_implicit_run(self):
        fragments = ("steps: 20", LIGHT, IQN)
        r1, one = run("threads-1", *fragments)
        out = scratch("threads-2")
        r2 = lbmlsm("run", FILLED, "--out", out, "--quiet", "--threads", "2",
                    *sum((["--set", f] for f in fragments), []))
        self.assertEqual(r1.returncode, 0, r1.stderr)
        self.assertEqual(r2.returncode, 0, r2.stderr)
        self.assertGreater(summary(one)["implicit_coupling"]["iterations"], 60)  # restores happened
        same_rows(self, observables(one), observables(out))
        self.assertEqual(summary(one)["implicit_coupling"], summary(out)["implicit_coupling"])

    def test_restart_continues_an_implicit_run_bit_for_bit(self):
        # IQN-ILS with reuse: the continued run needs the reused columns from the checkpoint.
        fragments = ("steps: 24 output { checkpoint_every: 12 }", LIGHT,
                     "coupling { implicit { tolerance: 1e-3 reuse: 2 } }")
        r, full = run("restart-full", *fragments)
        self.assertEqual(r.returncode, 0, r.stderr)
        r, cont = run("restart-cont", *fragments,
                      extra=("--restart", os.path.join(full, "checkpoint_12.h5")))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(summary(cont)["restart"]["step"], 12)
        a, b = observables(full), observables(cont)
        same_rows(self, a, b)
        # Rows 13..24 were computed by the continued run, and they move.
        self.assertFalse(np.array_equal(a["mean_radial_displacement"][13:], a["mean_radial_displacement"][1:13]))

    def test_non_convergence_warns_or_stops(self):
        r, out = run("unconverged", "steps: 3", LIGHT,
                     "coupling { implicit { max_iterations: 2 tolerance: 1e-12 stop_unconverged: true } }")
        self.assertNotEqual(r.returncode, 0)
        error = summary(out)["error"]
        self.assertIn("implicit coupling did not converge at step 1", error)
        self.assertIn("after 2 iterations exceeds coupling.implicit.tolerance = 1e-12", error)


class Refusals(unittest.TestCase):
    def test_a_participant_that_cannot_repeat_a_step_is_refused_before_the_run(self):
        r = lbmlsm("check", CAVITY, "--set", "steps: 5 shell { middle_radius: 8 thickness: 3 }",
                   "--set", "coupling { implicit { } }")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("coupling.implicit, which prescribed_solid does not implement", r.stderr)
        self.assertIn("implicit_coupling", r.stderr)
        # Ours list it: the same field with solid_solver and fluid_solver is accepted.
        r = lbmlsm("check", FILLED, "--set", "steps: 5 shell { middle_radius: 8 thickness: 3 }",
                   "--set", "coupling { implicit { } }")
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_recording_an_implicit_run_is_refused(self):
        out = scratch("record")
        r = lbmlsm("run", FILLED, "--out", out, "--quiet", "--set", "steps: 3", "--set", LIGHT,
                   "--set", IQN, "--record", os.path.join(out, "trace.h5"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--record: a coupling trace of an implicit run", summary(out)["error"])


if __name__ == "__main__":
    unittest.main()
