#!/usr/bin/python3
"""`lbmlsm figure 8 --scale 0.2`: empty shells (R = 10, h = 2) hitting the hard wall of Eq. (18)
at four Young's moduli, end to end through the launcher, and the figure's outputs (issue 10,
docs/impact_figures.md).

Asserts the CSV's documented columns and normalisation, the figure's finding against the
mechanics (the mean velocity reverses; the rebound speed is below v0 by energy conservation and
above 0.5 v0), the momentum balance of the wall force, and the reuse of completed runs."""
import csv
import json
import math
import os
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lbmlsm_testing import lbmlsm, observables, scratch  # noqa: E402

SCALE = 0.2
R = 50 * SCALE
CF = 1 / math.sqrt(3)
V0 = 0.02
LABELS = ["E=25/16", "E=25/8", "E=25/4", "E=25/2"]


class ImpactFigure8(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("fig8")
        started = time.monotonic()
        cls.result = lbmlsm("figure", "8", "--scale", str(SCALE), "--out", cls.out)
        cls.first_seconds = time.monotonic() - started
        if cls.result.returncode != 0:
            raise AssertionError(f"lbmlsm figure 8 failed:\n{cls.result.stdout}\n{cls.result.stderr}")
        with open(os.path.join(cls.out, "fig8.csv")) as f:
            cls.rows = list(csv.reader(f))
        with open(os.path.join(cls.out, "fig8_findings.json")) as f:
            cls.findings = json.load(f)

    def test_outputs_exist(self):
        for name in ("fig8.png", "fig8.csv", "fig8_findings.json"):
            self.assertGreater(os.path.getsize(os.path.join(self.out, name)), 0, name)

    def test_csv_columns_and_normalisation(self):
        header, body = self.rows[0], self.rows[1:]
        self.assertEqual(header, ["step", "t_cf_over_R"] + [f"vx_over_v0[{x}]" for x in LABELS])
        steps = int(round(40 * R / CF))  # 40 R/c_f (docs/impact_figures.md)
        self.assertEqual(len(body), steps + 1)
        for row in body[:: max(1, steps // 20)]:
            # The CSV holds 9 significant digits: relative error <= 5e-9.
            self.assertAlmostEqual(float(row[1]), int(row[0]) * CF / R, delta=1e-8 * max(1, float(row[1])))
        # At t = 0 every node moves at -v0: the mean is -v0 up to the rounding of a sum of
        # N ~ 10^3 equal terms (N eps relative, < 1e-12).
        for value in body[0][2:]:
            self.assertAlmostEqual(float(value), -1.0, delta=1e-12)

    def test_csv_matches_the_runs_observables(self):
        """Each column is /observables/mean_velocity x of its run divided by v0."""
        for k, run in enumerate(self.findings["runs"]):
            v = observables(run["run"])["mean_velocity"][:, 0] / V0
            for i in range(0, len(v), 97):
                self.assertAlmostEqual(float(self.rows[1 + i][2 + k]), v[i], delta=5e-9 * max(1, abs(v[i])))

    def test_the_empty_shell_reverses_and_leaves_slower_than_v0(self):
        for run in self.findings["runs"]:
            with self.subTest(run=run["label"]):
                self.assertIsNotNone(run["reversal_time"], "the mean velocity never reversed")
                self.assertIsNotNone(run["contact_end"], "the shell did not leave the wall")
                reb = run["rebound_velocity"]
                # Upper bound: energy. Kinetic energy of the centre of mass M V^2/2 can only
                # take what the elastic and wall energies (>= 0) give back of M v0^2/2, so
                # V <= v0 up to the integrator's energy error (the walls' own test bounds it
                # below 1e-3 relative; 1 - V/v0 is ~1e-2 here). Lower bound 0.5: the paper's
                # "slightly lower than v0"; at most 75 % of the energy may stay in ringing.
                self.assertLess(reb, 1.0)
                self.assertGreater(reb, 0.5)
        check = [c for c in self.findings["checks"] if c["claim"].startswith("every empty shell")]
        self.assertEqual(len(check), 1)
        self.assertTrue(check[0]["holds"])

    def test_contact_time_falls_with_E(self):
        """A stiffer shell deforms less and regains its shape sooner (paper Fig. 8); measured at
        R = 10: 29.5, 21.0, 15.6, 12.2 R/c_f for E = 25/16 ... 25/2, far apart (a ratio of 1.3
        per doubling), so the ordering is not at the mercy of the contact threshold."""
        times = [r["contact_time"] for r in self.findings["runs"]]
        self.assertNotIn(None, times)
        for softer, stiffer in zip(times, times[1:]):
            self.assertGreater(softer, 1.15 * stiffer)

    def test_wall_impulse_equals_the_momentum_change(self):
        """Newton: the only external force is the wall's, so sum_t F_wall dt = M (V(T) - V(0)),
        M = N rho_s (node mass rho_s dx^3). With one LSM substep per coupling step velocity
        Verlet kicks by (F_n + F_n+1)/2, so the trapezoidal sum of the recorded forces is the
        momentum change exactly (measured: 7e-15 relative, round-off). With 2 substeps (E >=
        25/4) the mid-step forces are not recorded and the sum is the trapezoidal rule at twice
        the substep: measured 4e-7 relative; the tolerance 1e-5 is 25 x that."""
        for run in self.findings["runs"]:
            o = observables(run["run"])
            force = o["wall_force"]
            impulse = float(0.5 * (force[1:] + force[:-1]).sum())
            with open(os.path.join(run["run"], "summary.json")) as f:
                nodes = json.load(f)["plan"]["solid_solver"]["node_count"]
            change = nodes * 11.25 * (o["mean_velocity"][-1, 0] - o["mean_velocity"][0, 0])
            with self.subTest(run=run["label"]):
                self.assertGreater(impulse, 0)
                self.assertAlmostEqual(impulse / change, 1.0, delta=1e-5)

    def test_rerun_reuses_completed_runs(self):
        """A second `figure 8` finds every run completed with the same scene and only redraws;
        a run whose summary says it failed is run again."""
        summary_path = os.path.join(self.findings["runs"][0]["run"], "summary.json")
        with open(summary_path) as f:
            s = json.load(f)
        s["status"] = "failed"
        with open(summary_path, "w") as f:
            json.dump(s, f)
        with open(os.path.join(self.out, "fig8.csv")) as f:
            before = f.read()
        again = lbmlsm("figure", "8", "--scale", str(SCALE), "--out", self.out)
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertEqual(again.stderr.count("reusing"), 3, again.stderr)
        self.assertEqual(again.stderr.count("$ "), 1, again.stderr)
        with open(os.path.join(self.out, "fig8.csv")) as f:
            self.assertEqual(f.read(), before)  # the runs are deterministic (bit-identical)


if __name__ == "__main__":
    unittest.main()
