"""`scripts/lbmlsm conformance` (docs/protocol.md, Conformance) against real and broken participants.

Our four participants (solid_solver, fluid_solver, prescribed_solid, the Python prescribed solid)
pass every case. Each variant of tests/integration/broken_participant.py breaks one protocol
rule; the suite must fail exactly the case that tests that rule, with a readable reason on the
case's FAIL line, exit 1, and pass the others (so a failure points at the broken rule, not at
everything after it). Scenes are small (R = 8, h = 3, the suite's default shell): one case
takes a fraction of a second, except coupler-gone against a participant that hangs (10 s).
"""
import itertools
import os
import re
import sys
import unittest

from lbmlsm_testing import REPO, SCENARIOS, lbmlsm, scratch

BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))
PRESCRIBED = ["--scene", f"{SCENARIOS}/prescribed_oscillation.textproto"]
BROKEN = [sys.executable, os.path.join(REPO, "tests", "integration", "broken_participant.py")]
RUNS = itertools.count()
CASES = ["handshake", "version-refusal", "setup", "step-order", "array-size", "non-finite",
         "shutdown", "early-shutdown", "coupler-gone"]


def conformance(role, command, scene_args=()):
    # The participant logs go to a scratch directory (removed at exit), not to a temporary
    # directory the suite would keep on failure.
    logs = scratch(f"conformance-{next(RUNS)}")
    return lbmlsm("conformance", "--role", role, *scene_args, "--logs", logs, "--", *command,
                  timeout=300)


def verdicts(output):
    """{case: (PASS|FAIL, reason)} from the suite's one line per case."""
    found = {}
    for line in output.splitlines():
        m = re.match(r"(PASS|FAIL) ([\w-]+): (.*)", line)
        if m:
            found[m.group(2)] = (m.group(1), m.group(3))
    return found


class OurParticipantsConform(unittest.TestCase):
    def check_passes(self, role, command, scene_args=()):
        r = conformance(role, command, scene_args)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        v = verdicts(r.stdout)
        self.assertEqual(sorted(v), sorted(CASES), r.stdout)
        self.assertTrue(all(status == "PASS" for status, _ in v.values()), r.stdout)
        self.assertIn("PASSED all 9 cases", r.stdout)

    def test_solid_solver(self):
        self.check_passes("solid", [os.path.join(BUILD, "bin", "solid_solver")])

    def test_fluid_solver(self):
        self.check_passes("fluid", [os.path.join(BUILD, "bin", "fluid_solver")])

    def test_prescribed_solid(self):
        self.check_passes("solid", [os.path.join(BUILD, "bin", "prescribed_solid")], PRESCRIBED)

    def test_prescribed_solid_at_rest(self):
        # docs/protocol.md: a solid that implements only the shell at rest is tested with the
        # rigid cavity scene (prescribed { kind: REST }).
        self.check_passes("solid", [os.path.join(BUILD, "bin", "prescribed_solid")],
                          ["--scene", f"{SCENARIOS}/rigid_cavity.textproto"])

    def test_python_prescribed_solid(self):
        self.check_passes("solid", [sys.executable, os.path.join(REPO, "clients", "python",
                                                                 "prescribed_solid.py")],
                          PRESCRIBED)


class BrokenParticipantsFail(unittest.TestCase):
    """bug -> (the cases that must fail, words their reasons must contain)."""
    EXPECTED = {
        "wrong-version": (["handshake"], "protocol_version is 2"),
        "ignores-step-order": (["step-order"], "instead of Error"),
        "wrong-array-size": (["array-size"], "instead of Error"),
        "accepts-nan": (["non-finite"], "NaN"),
        "no-goodbye": (["shutdown", "early-shutdown"], "Goodbye"),
        "hangs-on-coupler-loss": (["coupler-gone"], "still running"),
    }

    def test_each_broken_variant_fails_its_case(self):
        for bug, (cases, reason) in self.EXPECTED.items():
            with self.subTest(bug=bug):
                r = conformance("solid", BROKEN + ["--bug", bug], PRESCRIBED)
                self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
                v = verdicts(r.stdout)
                self.assertEqual(sorted(v), sorted(CASES), r.stdout)
                failed = sorted(c for c, (status, _) in v.items() if status == "FAIL")
                self.assertEqual(failed, sorted(cases), r.stdout)
                for case in cases:
                    self.assertIn(reason, v[case][1], r.stdout)
                self.assertIn(f"FAILED {len(cases)} of {len(CASES)} cases ({', '.join(cases)})",
                              r.stdout)

    def test_usage_errors(self):
        r = lbmlsm("conformance", "--role", "solid")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("give the participant's command after --", r.stderr)
        r = lbmlsm("conformance", "--role", "solid", "--case", "nonsense", "--", "true")
        self.assertEqual(r.returncode, 2)
        self.assertIn("unknown case nonsense", r.stdout)

    def test_a_program_that_is_not_a_participant(self):
        r = lbmlsm("conformance", "--role", "solid", "--case", "handshake", "--logs",
                   scratch("conformance-true"), "--", "true")
        self.assertEqual(r.returncode, 1)
        self.assertIn("FAIL handshake: the participant exited with code 0", r.stdout)


if __name__ == "__main__":
    unittest.main()
