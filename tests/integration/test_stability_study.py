"""`lbmlsm study stability` (issue 11): the suite's classifier and its table, end to end.

Four cases at R = 8, h = 3 through the real processes, one per outcome the table can show
except `failed` (which must never happen in a real run; it is checked on the classifier itself):
- `stiff_E100_substeps1` is refused before step 0 by the LSM stable-time-step check
  (omega_max dt = 6.3 >= 2 at one substep, docs/stability.md);
- `thinnest_h2` completes; its "frequency error" is the run's own summary.json relative_error
  (the study adds no arithmetic to the number it reports);
- `light_rho0.1` (rho_s/rho_f = 0.1, the added-mass regime) is stopped by the solid wall-speed
  guard within its first few steps (measured: step 3);
- `adhesive_eps5_substeps1` is stopped by the wall-aware stable-step guard (measured: step 75),
  when the shell is deep enough in the wall, not at the start.
Then --docs: the table replaces exactly the text between the markers of a file, and is appended
with markers to a file that has none. The classifier: a crash with no guard's words is `failed`
and makes the study exit 1 (a defect must not pass as a guard).
"""
import json
import os
import subprocess
import sys
import unittest

from lbmlsm_testing import REPO, lbmlsm, scratch, summary

sys.path.insert(0, os.path.join(REPO, "scripts", "validation"))
import stability_study  # noqa: E402

CASES = ["stiff_E100_substeps1", "thinnest_h2", "light_rho0.1", "adhesive_eps5_substeps1"]


class StabilityStudy(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("stability")
        cls.docs = os.path.join(cls.out, "page.md")
        with open(cls.docs, "w") as f:
            f.write("# Page\nbefore\n<!-- stability-study:begin -->\nold table\n"
                    "<!-- stability-study:end -->\nafter\n")
        args = ["study", "stability", "--radius", "8", "--out", cls.out, "--docs", cls.docs]
        for case in CASES:
            args += ["--case", case]
        cls.result = lbmlsm(*args)
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)
        with open(os.path.join(cls.out, "stability.json")) as f:
            cls.rows = {r["case"]: r for r in json.load(f)}

    def test_each_outcome_and_guard(self):
        self.assertEqual(self.result.returncode, 0)
        self.assertEqual(set(self.rows), set(CASES))
        refused = self.rows["stiff_E100_substeps1"]
        self.assertEqual((refused["outcome"], refused["guard"], refused["steps"]),
                         ("refused", "LSM stable time step", 0))
        self.assertIn("velocity Verlet needs dt <", refused["message"])
        light = self.rows["light_rho0.1"]
        self.assertEqual((light["outcome"], light["guard"]), ("stopped", "solid wall speed (Mach)"))
        self.assertTrue(1 <= light["steps"] <= 20, light["steps"])
        self.assertIn("Mach", light["message"])
        wall = self.rows["adhesive_eps5_substeps1"]
        self.assertEqual((wall["outcome"], wall["guard"]), ("stopped", "LSM stable time step"))
        # The outer surface starts 2 lattice units from the wall (R = 8); one substep becomes
        # unstable only within ~1 of it (omega dt >= 2 needs U'' ~ 30 at eps = 5, measured at
        # r_x - r_x,w = 0.98), which at v0 = 0.02 takes at least (2 - 1)/0.02 = 50 steps: an
        # earlier stop would be a false alarm of the wall-aware guard.
        self.assertTrue(50 <= wall["steps"] < wall["steps_requested"], wall["steps"])
        self.assertIn("omega dt", wall["message"])

    def test_stable_case_reports_the_runs_own_error(self):
        stable = self.rows["thinnest_h2"]
        self.assertEqual(stable["outcome"], "stable")
        s = summary(os.path.join(self.out, "thinnest_h2"))
        self.assertEqual(stable["measured"], f"frequency error {100 * s['relative_error']:+.2f} %")
        self.assertEqual(s["steps"], stable["steps_requested"])

    def test_docs_markers(self):
        with open(self.docs) as f:
            text = f.read()
        self.assertTrue(text.startswith("# Page\nbefore\n<!-- stability-study:begin -->\n"
                                        "Stability suite at R = 8, h = 3"), text[:120])
        self.assertTrue(text.endswith("<!-- stability-study:end -->\nafter\n"), text[-80:])
        self.assertNotIn("old table", text)
        for case in CASES:
            self.assertEqual(text.count(f"| `{case}` |"), 1, case)
        with open(os.path.join(self.out, "stability.md")) as f:
            self.assertIn(f.read(), text)

    def test_docs_without_markers_get_them_appended(self):
        out = scratch("stability-append")
        page = os.path.join(out, "page.md")
        with open(page, "w") as f:
            f.write("# Other page\n")
        # --reuse: the case recorded above is read back, no run.
        case_dir = os.path.join(out, "stiff_E100_substeps1")
        os.makedirs(case_dir)
        with open(os.path.join(case_dir, "stability_case.json"), "w") as f:
            json.dump(self.rows["stiff_E100_substeps1"], f)
        r = lbmlsm("study", "stability", "--radius", "8", "--out", out, "--docs", page, "--reuse",
                   "--case", "stiff_E100_substeps1")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(page) as f:
            text = f.read()
        self.assertTrue(text.startswith("# Other page\n\n<!-- stability-study:begin -->\n"))
        self.assertTrue(text.endswith("<!-- stability-study:end -->\n"))

    def test_a_crash_without_a_guard_is_failed(self):
        crash = subprocess.CompletedProcess([], -11, stdout="", stderr="Segmentation fault\n")
        self.assertEqual(stability_study.classify(crash, {"status": "failed", "steps": 12})[0],
                         "failed")
        self.assertEqual(stability_study.classify(crash, None)[0], "failed")
        # A guard's message that also names a scene field is attributed to the guard, not to the
        # field's keyword (the prefixes are matched first).
        text = ("fluid guard: Mach number 0.5 at lattice node 3 exceeds the stop limit Mach 0.4; "
                "lower the wall speed or shell.substeps")
        self.assertEqual(stability_study.guard_of(text)[0], "fluid Mach number")


if __name__ == "__main__":
    unittest.main()
