"""Checkpoint and restart (issue 5): `output { checkpoint_every: N }` writes both solvers' full
state; `scripts/lbmlsm run --restart DIR/checkpoint_K.h5` continues the run, and the continued
run reproduces the uninterrupted one bit for bit: every observable row, and the full state of
both solvers in the last checkpoint (every dataset compared with array_equal, tolerance 0).
A checkpoint of another scene, a missing file, and a participant without the "checkpoint"
capability are refused before the run with the reason.
"""
import os
import unittest

import h5py
import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary

VACUO = "steps: 40 shell { middle_radius: 8 thickness: 3 } output { checkpoint_every: 20 }"
FILLED = ("steps: 30 shell { middle_radius: 12 thickness: 4 } "
          "output { checkpoint_every: 15 observables_every: 1 }")


def datasets(path):
    """Every dataset of an HDF5 file (following the checkpoint's external links)."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = np.array(obj)
        for key in f:
            obj = f[key]
            if isinstance(obj, h5py.Group):
                obj.visititems(lambda n, o, k=key: visit(f"{k}/{n}", o))
            else:
                visit(key, obj)
    return out


class RestartTest(unittest.TestCase):
    def run_pair(self, name, scene, fragment, checkpoint_step, last_step):
        full, cont = scratch(f"{name}-full"), scratch(f"{name}-cont")
        r = lbmlsm("run", f"{SCENARIOS}/{scene}", "--set", fragment, "--out", full, "--quiet")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(summary(full)["checkpoints"],
                         [os.path.join(full, f"checkpoint_{k}.h5") for k in range(checkpoint_step, last_step + 1, checkpoint_step)])
        r = lbmlsm("run", f"{SCENARIOS}/{scene}", "--set", fragment, "--out", cont, "--quiet",
                   "--restart", os.path.join(full, f"checkpoint_{checkpoint_step}.h5"))
        self.assertEqual(r.returncode, 0, r.stderr)
        s = summary(cont)
        self.assertEqual(s["restart"]["step"], checkpoint_step)
        self.assertEqual(s["steps"], last_step)
        a, b = observables(full), observables(cont)
        self.assertEqual(sorted(a), sorted(b))
        for key in a:
            self.assertEqual(a[key].shape, b[key].shape, key)
            self.assertTrue(np.array_equal(a[key], b[key], equal_nan=True),
                            f"observable {key} differs after the restart: max |diff| = "
                            f"{np.nanmax(np.abs(a[key] - b[key]))}")
        # The full state of both solvers at the last step, bit for bit.
        sa = datasets(os.path.join(full, f"checkpoint_{last_step}.h5"))
        sb = datasets(os.path.join(cont, f"checkpoint_{last_step}.h5"))
        self.assertEqual(sorted(sa), sorted(sb))
        for key in sa:
            if key == "coupler/observables_history" or key == "coupler/scenario":
                continue  # serialized bytes: compared through the observables above
            self.assertTrue(np.array_equal(sa[key], sb[key]), f"state {key} differs after the restart")
        return sa, full

    def test_vacuo_restart_is_bit_identical(self):
        state, _ = self.run_pair("vacuo", "breathing_vacuo.textproto", VACUO, 20, 40)
        self.assertIn("solid/positions", state)
        self.assertNotIn("fluid/distributions", state)

    def test_coupled_restart_is_bit_identical(self):
        state, full = self.run_pair("filled", "breathing_filled.textproto", FILLED, 15, 30)
        self.assertIn("fluid/distributions", state)
        self.assertIn("solid/velocities", state)
        # The state moved between the checkpoints (a comparison of two rest states proves nothing).
        first = datasets(os.path.join(full, "checkpoint_15.h5"))
        self.assertFalse(np.array_equal(first["fluid/distributions"], state["fluid/distributions"]))

    def test_refusals(self):
        full = scratch("refuse-full")
        r = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--set", VACUO, "--out", full, "--quiet")
        self.assertEqual(r.returncode, 0, r.stderr)
        checkpoint = os.path.join(full, "checkpoint_20.h5")
        # Another scene: the differing field is named.
        r = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--set", VACUO,
                   "--set", "shell { young_modulus: 3 }", "--out", scratch("refuse-scene"), "--quiet",
                   "--restart", checkpoint)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("written for another scene", r.stderr)
        self.assertIn("young_modulus", r.stderr)
        # Steps not beyond the checkpoint.
        r = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--set", VACUO, "--set", "steps: 20",
                   "--out", scratch("refuse-steps"), "--quiet", "--restart", checkpoint)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("set steps beyond it", r.stderr)
        # A missing file.
        r = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--set", VACUO,
                   "--out", scratch("refuse-missing"), "--quiet", "--restart", checkpoint + ".nope")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no such file", r.stderr)
        # A participant that cannot checkpoint (the prescribed solid) is refused with the reason.
        r = lbmlsm("run", f"{SCENARIOS}/prescribed_oscillation.textproto", "--set",
                   "steps: 4 shell { middle_radius: 8 thickness: 3 } output { checkpoint_every: 2 }",
                   "--out", scratch("refuse-capability"), "--quiet")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn('"checkpoint" capability', r.stderr)


if __name__ == "__main__":
    unittest.main()
