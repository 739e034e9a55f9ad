"""`scripts/lbmlsm bench coupled` on a small filled shell (R = 8, h = 3, 20 steps): the output
format (its last line exactly `coupled step: <ms> ms per step; roofline <ms> ms; ratio <x>`),
the ratio is the whole step over the roofline, and the independently measured parts (solid and
fluid compute, exchange, waiting) add up to the whole step (the coupler's loop time).
"""
import json
import os
import re
import subprocess
import unittest

from lbmlsm_testing import REPO, scratch

LAST_LINE = re.compile(r"^coupled step: ([0-9]+\.[0-9]{3}) ms per step; roofline ([0-9]+(?:\.[0-9]+)?) ms; "
                       r"ratio ([0-9]+\.[0-9])$")


class BenchCoupled(unittest.TestCase):
    def test_output_format_and_parts_add_up(self):
        figures = os.path.join(scratch("bench-coupled"), "bench.json")
        result = subprocess.run(
            ["/usr/bin/python3", os.path.join(REPO, "scripts", "lbmlsm"), "bench", "coupled", "--steps", "20",
             "--set", "shell { middle_radius: 8 thickness: 3 }", "--stream-passes", "3", "--json", figures],
            capture_output=True, text=True, timeout=300)
        self.assertEqual(result.returncode, 0, result.stdout + result.stderr)
        lines = result.stdout.strip().splitlines()
        m = LAST_LINE.match(lines[-1])
        self.assertIsNotNone(m, f"last line: {lines[-1]!r}")
        whole_ms, roofline_ms, ratio = (float(g) for g in m.groups())
        for label in ("whole step", "solid compute", "fluid compute", "classification", "Eq. 13",
                      "lattice", "Eq. 16", "exchange", "waiting", "19-array in-place bandwidth"):
            self.assertTrue(any(line.strip().startswith(label) for line in lines), f"no '{label}' line")

        with open(figures) as f:
            data = json.load(f)
        parts, fluid = data["parts_seconds"], data["fluid_parts_seconds"]
        self.assertEqual(data["steps"], 20)
        self.assertAlmostEqual(parts["whole"] * 1e3, whole_ms, delta=1e-3)
        # Printed to 3 decimals (whole), 4 significant digits (roofline), 1 decimal (ratio).
        self.assertAlmostEqual(data["roofline_seconds"] * 1e3, roofline_ms, delta=5e-4 * roofline_ms)
        self.assertAlmostEqual(ratio, parts["whole"] / data["roofline_seconds"], delta=0.051)
        # Roofline: 304 B per fluid node over the measured 19-array bandwidth (median of medians).
        bandwidth = sorted(b[0] for b in data["bandwidths_gbs"])
        median = 0.5 * (bandwidth[0] + bandwidth[-1]) if len(bandwidth) == 2 else bandwidth[len(bandwidth) // 2]
        self.assertAlmostEqual(data["roofline_seconds"], data["fluid_nodes"] * 304 / (median * 1e9),
                               delta=1e-9 * data["roofline_seconds"])
        # Every part was measured (positive), the fluid's four named parts lie within its compute.
        for name in ("solid", "fluid", "exchange_coupler", "exchange_participants"):
            self.assertGreater(parts[name], 0, name)
        for name in ("classification", "eq13", "lattice", "eq16"):
            self.assertGreater(fluid[name], 0, name)
        self.assertGreaterEqual(fluid["other"], 0)
        # Waiting = the coupler's blocked time minus what the participants report doing meanwhile:
        # it can only be negative by the last reply's send time, which no step reports. That one
        # send, spread over the 20 steps, is what the bound allows: 1 % of the step, or 10 ms / 20
        # steps when a busy CI machine delays that single send (measured once: -0.28 ms per step,
        # i.e. a 5.6 ms send, at load 4 with a paper-scale run beside the test).
        self.assertGreater(parts["waiting"], -max(0.01 * parts["whole"], 0.010 / 20))
        # The parts add up to the whole step. Not covered by any part: the coupler writing an
        # observables row per step and summary.json once a second, measured at 0.3 % of the step
        # on this scene; 10 % allows for the scheduling of a shared CI machine inside those
        # untimed sections. Double counting or a missing part would be tens of per cent.
        self.assertLess(abs(parts["sum"] - parts["whole"]), 0.10 * parts["whole"],
                        f"parts {parts['sum'] * 1e3:.3f} ms vs whole {parts['whole'] * 1e3:.3f} ms")


if __name__ == "__main__":
    unittest.main()
