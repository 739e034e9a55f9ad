"""Checkpoint and restart (issue 5): `output { checkpoint_every: N }` writes both solvers' full
state; `scripts/lbmlsm run --restart DIR/checkpoint_K.h5` continues the run, and the continued
run reproduces the uninterrupted one bit for bit: the rows K+1..N it computed (rows 0..K are
copied from the checkpoint and only show that the copy is exact), and the full state of both
solvers in the last checkpoint (every dataset compared with array_equal, tolerance 0).
That the continued rows come from the checkpoint's state, not from a fresh start: a restart
from a copy of the checkpoint with one solver's state perturbed differs from step K+1 on.
A checkpoint of another scene, a missing file, and a participant without the "checkpoint"
capability are refused before the run with the reason.
"""
import os
import shutil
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
        # One row per step (observables_every: 1): the continued run computed rows K+1..N itself.
        np.testing.assert_array_equal(a["step"], np.arange(last_step + 1))
        np.testing.assert_array_equal(b["step"], np.arange(last_step + 1))
        after = a["step"] > checkpoint_step
        self.assertGreater(last_step, checkpoint_step + 1)  # at least two computed rows
        self.assertEqual(int(after.sum()), last_step - checkpoint_step)
        for key in a:
            self.assertEqual(a[key].shape, b[key].shape, key)
            self.assertEqual(a[key].dtype, b[key].dtype, key)
            # Rows 0..K are copied from the checkpoint's history: exact copies.
            self.assertTrue(a[key][~after].tobytes() == b[key][~after].tobytes(),
                             f"observable {key}: the rows up to the checkpoint were not copied exactly")
            # Rows K+1..N, computed by the continued run: bit for bit (tobytes: -0 != +0, NaN == NaN).
            self.assertTrue(a[key][after].tobytes() == b[key][after].tobytes(),
                             f"observable {key} differs after the restart: max |diff| = "
                             f"{np.nanmax(np.abs(a[key][after] - b[key][after]))}")
        # The comparison can tell a continuation from a fresh start: the uninterrupted run's rows
        # K+1..N differ from its rows 1..N-K (what a solver that ignored its checkpoint and
        # started over from the initial state would produce).
        for key in self.moving:
            self.assertFalse(np.array_equal(a[key][after], a[key][1:last_step - checkpoint_step + 1]), key)
        # The full state of both solvers at the last step, bit for bit.
        sa = datasets(os.path.join(full, f"checkpoint_{last_step}.h5"))
        sb = datasets(os.path.join(cont, f"checkpoint_{last_step}.h5"))
        self.assertEqual(sorted(sa), sorted(sb))
        for key in sa:
            if key == "coupler/observables_history" or key == "coupler/scenario":
                continue  # serialized bytes: compared through the observables above
            self.assertTrue(np.array_equal(sa[key], sb[key]), f"state {key} differs after the restart")
        return sa, full, a

    def restart_perturbed(self, name, scene, fragment, full, checkpoint_step, dataset, full_rows):
        """Restarts from a copy of checkpoint K with `dataset` perturbed: the rows up to K are the
        saved ones, the computed rows differ from the uninterrupted run from step K+1 on."""
        copy = scratch(f"{name}-perturbed-checkpoint")
        for suffix in (".h5", ".solid.h5", ".fluid.h5"):
            source = os.path.join(full, f"checkpoint_{checkpoint_step}{suffix}")
            if os.path.exists(source):
                shutil.copy(source, copy)
        checkpoint = os.path.join(copy, f"checkpoint_{checkpoint_step}.h5")
        # Written in the participant's own file: a write through the coupler's external link
        # reached the disk only when h5py let go of the linked file, after the run had started.
        # A relative change of 1e-6 in one value: far above round-off (a changed last bit would
        # do), far below anything that could make the run unstable.
        side = dataset.split("/")[0]
        with h5py.File(os.path.join(copy, f"checkpoint_{checkpoint_step}.{side}.h5"), "r+") as f:
            f[dataset][0, 0] = f[dataset][0, 0] * (1 + 1e-6) + 1e-9
        out = scratch(f"{name}-perturbed")
        r = lbmlsm("run", f"{SCENARIOS}/{scene}", "--set", fragment, "--out", out, "--quiet",
                   "--restart", checkpoint)
        self.assertEqual(r.returncode, 0, r.stderr)
        rows = observables(out)
        after = rows["step"] > checkpoint_step
        first = int(np.argmax(after))  # the row of step K+1
        for key in self.moving:
            self.assertTrue(rows[key][~after].tobytes() == full_rows[key][~after].tobytes(), key)
        # The first computed row already sees the perturbed state.
        self.assertTrue(any(not np.array_equal(rows[key][first], full_rows[key][first])
                            for key in self.moving), f"{dataset} perturbed: step K+1 unchanged")

    # Observables that change every step of a breathing shell (the fresh-start check above).
    moving = ["mean_radial_displacement", "kinetic_energy"]

    def test_vacuo_restart_is_bit_identical(self):
        state, full, rows = self.run_pair("vacuo", "breathing_vacuo.textproto", VACUO, 20, 40)
        self.assertIn("solid/positions", state)
        self.assertNotIn("fluid/distributions", state)
        self.restart_perturbed("vacuo", "breathing_vacuo.textproto", VACUO, full, 20,
                               "solid/velocities", rows)

    def test_coupled_restart_is_bit_identical(self):
        self.moving = ["mean_radial_displacement", "kinetic_energy", "fluid_kinetic_energy"]
        state, full, rows = self.run_pair("filled", "breathing_filled.textproto", FILLED, 15, 30)
        self.assertIn("fluid/distributions", state)
        self.assertIn("solid/velocities", state)
        # The state moved between the checkpoints (a comparison of two rest states proves nothing).
        first = datasets(os.path.join(full, "checkpoint_15.h5"))
        self.assertFalse(np.array_equal(first["fluid/distributions"], state["fluid/distributions"]))
        # The fluid's state is read from its file (the solid's is shown by the vacuo test).
        self.restart_perturbed("filled", "breathing_filled.textproto", FILLED, full, 15,
                               "fluid/distributions", rows)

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
