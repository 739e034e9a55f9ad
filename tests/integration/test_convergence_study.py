"""`lbmlsm study convergence` (issue 11): the in-vacuo breathing mode at R = 10, 15, 20 with
h = R/5 and steps ∝ R, through the real processes.

What is asserted, and why:
1. The outputs exist with the documented columns (convergence.csv, .md, .png, .json), one row
   per radius, steps scaled with R (400, 600, 800 for the scene's 2000 at R = 50).
2. The error against Eq. (B23) falls with resolution, and at the observed order of the model's
   known leading error: the shell's surface nodes carry a deficit of springs that makes the
   network softer by ≈ 24 % / h (docs/validation.md, Fig. 3; test_breathing_vacuo.py checks
   h × error at R = 20 and 50), so at fixed h/R the error goes like 1/R plus a smaller 1/R²
   term of the same sign, i.e. an observed order p slightly above 1. Measured p = 1.176 for
   these radii; asserted 1.0 < p < 1.35 (a model whose error did not fall like 1/h, e.g. a
   constant error of a wrong spring constant, gives p ≈ 0 and fails).
3. Each row's error is the run's own summary.json relative_error (the study adds no arithmetic
   of its own to the number it reports).
"""
import csv
import json
import os
import unittest

from lbmlsm_testing import SCENARIOS, lbmlsm, scratch, summary


class ConvergenceStudy(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("convergence")
        cls.result = lbmlsm("study", "convergence", f"{SCENARIOS}/breathing_vacuo.textproto",
                            "--radii", "10,15,20", "--out", cls.out)
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)

    def test_outputs_and_scaling(self):
        self.assertEqual(self.result.returncode, 0)
        for name in ("convergence.csv", "convergence.md", "convergence.png", "convergence.json"):
            self.assertTrue(os.path.getsize(os.path.join(self.out, name)) > 100, name)
        with open(os.path.join(self.out, "convergence.csv")) as f:
            rows = list(csv.DictReader(f))
        for column in ("middle_radius", "thickness", "steps", "wall_seconds", "relative_error"):
            self.assertIn(column, rows[0])
        self.assertEqual([float(r["middle_radius"]) for r in rows], [10, 15, 20])
        self.assertEqual([float(r["thickness"]) for r in rows], [2, 3, 4])
        self.assertEqual([int(r["steps"]) for r in rows], [400, 600, 800])
        for r in rows:
            s = summary(os.path.join(self.out, f"R{float(r['middle_radius']):g}"))
            self.assertEqual(float(r["relative_error"]), s["relative_error"])
            self.assertGreater(float(r["wall_seconds"]), 0)

    def test_error_falls_at_the_surface_deficit_order(self):
        with open(os.path.join(self.out, "convergence.json")) as f:
            data = json.load(f)
        errors = [abs(r["relative_error"]) for r in data["rows"]]
        self.assertTrue(errors[0] > errors[1] > errors[2], errors)
        p = data["observed_order"][""]
        self.assertGreater(p, 1.0)
        self.assertLess(p, 1.35)
        self.assertIn(f"p = {p:.3f}", self.result.stdout)


if __name__ == "__main__":
    unittest.main()
