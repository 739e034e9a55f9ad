"""The membrane surface correction (shell { surface_correction: MEMBRANE }, docs/scenarios.md)
through the real processes, R = 16, h = 4 (E = 67.5, rho_s = 11.25, strain 1e-3, 300 steps,
~12 periods), against the paper's model (NONE) on the same shell.

1. The corrected run rings at the breathing mode of its own corrected network, computed
   independently in numpy (spring_network_modes.py: scales s_i = 16 / T_i and springs
   k (s_i + s_j) / 2 from the definition), to 1e-5 as the default in test_breathing_vacuo.
2. The correction removes the affine (Cauchy-Born) membrane deficit. Prediction, stated before
   the run: the default network's membrane stiffness is sum_i T_i / (16 N) = 0.89443 of the
   continuum's at this shell (spring_network_modes.membrane_scales), so if the deficit were only
   affine, omega_corrected / omega_default = 1 / sqrt(0.89443) = 1.05737, and the corrected
   error e_c = (1 + e_default) / 0.94574 - 1 (-0.96 % for the default's -6.33 %). What the
   affine picture leaves out is the non-affine relaxation of the under-coordinated surface
   nodes, which makes the corrected network a little softer still: measured -1.71 % here, 0.76
   point below the prediction (0.27 - 0.65 point at R = 20, h = 2 ... 10). Tolerance: e_c within
   (prediction - 1 point, prediction + 0.2 point), and the error must shrink at least 3-fold
   (measured 3.7 here, 3.7 - 4.7 at R = 20, h = 2 ... 10). A correction with the wrong
   T_bulk (say 15 or 17) moves e_c by ~3 points and fails.
3. The same nodes and springs; omega_max rises by a few per cent (4.6 % at R = 20, h = 4), and
   each run takes the substeps of the automatic rule omega_max dt <= 1.8 (kAutomaticOmegaDt,
   time_step_stability.hpp): the default 3 (omega_max <= sqrt(12k/M) = 5.37 rigorously), the
   corrected 4 once its omega_max passes 5.4, so the correction can cost one substep.
"""
import math
import unittest

import numpy as np

import spring_network_modes
from lbmlsm_testing import SCENARIOS, lbmlsm, scratch, summary

YOUNG_MODULUS, DENSITY, STRAIN = 67.5, 11.25, 0.001
RADIUS, THICKNESS, STEPS = 16, 4, 300


def run(correction):
    out = scratch(f"surface-correction-{correction}")
    result = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--out", out, "--quiet",
                    "--set", f"steps: {STEPS} shell {{ middle_radius: {RADIUS} "
                             f"thickness: {THICKNESS} initial_radial_strain: {STRAIN} "
                             f"surface_correction: {correction} }}")
    if result.returncode != 0:
        print(result.stdout, result.stderr)
    return out, result


class SurfaceCorrection(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.runs = {c: run(c) for c in ("NONE", "MEMBRANE")}

    def summary_of(self, correction):
        out, result = self.runs[correction]
        self.assertEqual(result.returncode, 0, result.stderr)
        return summary(out)

    def test_corrected_run_is_its_networks_normal_mode(self):
        s = self.summary_of("MEMBRANE")
        plan = s["plan"]["solid_solver"]
        self.assertIn("membrane surface correction", plan["description"])
        mode = spring_network_modes.breathing_mode(RADIUS, THICKNESS, YOUNG_MODULUS, DENSITY,
                                                   surface_correction="MEMBRANE")
        self.assertEqual(plan["node_count"], mode["nodes"])
        self.assertLess(mode["converged"], 1e-8)
        self.assertGreater(mode["weight"], 0.9)
        expected = spring_network_modes.verlet_frequency(mode["omega"], plan["time_step"])
        # 1e-5 as for the default network (test_breathing_vacuo.py: the springs' geometric
        # nonlinearity at strain 1e-3 leaves ~1e-6); the scales move omega by 5.7 %.
        self.assertLess(abs(s["frequency_measured"] / expected - 1), 1e-5,
                        f"measured {s['frequency_measured']}, corrected network {expected}")

    def test_error_against_b23_falls_by_the_affine_deficit(self):
        default, corrected = self.summary_of("NONE"), self.summary_of("MEMBRANE")
        self.assertEqual(default["frequency_analytic"], corrected["frequency_analytic"])
        scales = spring_network_modes.membrane_scales(
            spring_network_modes.shell_sites(RADIUS, THICKNESS))
        affine = math.sqrt(np.mean(1.0 / scales))  # sqrt(sum T_i / (16 N))
        self.assertAlmostEqual(affine, 0.94574, delta=1e-5)
        e_default, e_corrected = default["relative_error"], corrected["relative_error"]
        predicted = (1 + e_default) / affine - 1
        print(f"R = {RADIUS}, h = {THICKNESS}: error default {e_default:+.4%}, corrected "
              f"{e_corrected:+.4%}, affine prediction {predicted:+.4%}")
        self.assertLess(e_default, -0.05)  # the paper's model: the surface deficit
        self.assertGreater(e_corrected, predicted - 0.01)
        self.assertLess(e_corrected, predicted + 0.002)
        self.assertGreater(abs(e_default) / abs(e_corrected), 3.0)

    def test_same_nodes_springs_and_substeps(self):
        default = self.summary_of("NONE")["plan"]["solid_solver"]
        corrected = self.summary_of("MEMBRANE")["plan"]["solid_solver"]
        for key in ("node_count", "bond_count"):
            self.assertEqual(default[key], corrected[key], key)
        for plan in (default, corrected):
            # The automatic rule: the smallest n with omega_max / n <= 1.8 (one LBM step).
            self.assertEqual(plan["substeps"], math.ceil(plan["max_angular_frequency"] / 1.8))
            self.assertAlmostEqual(plan["time_step"] * plan["substeps"], 1.0, places=14)
        self.assertEqual(default["substeps"], 3)
        # The scaled surface springs raise omega_max a little.
        ratio = corrected["max_angular_frequency"] / default["max_angular_frequency"]
        self.assertGreater(ratio, 1.0)
        self.assertLess(ratio, 1.1)


if __name__ == "__main__":
    unittest.main()
