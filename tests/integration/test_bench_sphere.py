"""bench_fluid --sphere (issue 9): the paper's spherical fluid region stepped by the fast kernel.

Runs the bench on a small sphere (R = 8 in a 20^3 box, one repetition) and checks what it
reports against independent counts made here with numpy: the fluid nodes are the integer
offsets |X| < R from the box centre, the links every (fluid node, direction) pair whose
neighbour is not fluid (the 18 D3Q19 directions, periodic box). The printed roofline fraction
must equal roofline / step time to the printed digits. Timings themselves are not asserted
(the machine is shared).
"""
import os
import re
import subprocess
import unittest

import numpy as np

from lbmlsm_testing import REPO

BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))
BENCH = os.path.join(BUILD, "bin", "bench_fluid")
# D3Q19 directions 1..18: the 6 axes and the 12 face diagonals.
DIRECTIONS = [d for d in np.ndindex(3, 3, 3)
              if 0 < sum(abs(c - 1) for c in d) <= 2]


class BenchSphere(unittest.TestCase):
    def test_counts_and_fraction(self):
        radius, box = 8, 20
        env = dict(os.environ, OMP_NUM_THREADS="1")
        out = subprocess.run([BENCH, "--sphere", "--sphere-radius", str(radius), "--sphere-box",
                              str(box), "--repetitions", "1"], env=env, check=True,
                             capture_output=True, text=True, timeout=120).stdout
        m = re.search(r"sphere R=8 in 20\^3: (\d+) fluid nodes, (\d+) links: ([\d.]+) ms per step, "
                      r"[\d.]+ MLUPS \(fluid nodes\); 19-array bandwidth [\d.]+ GB/s; roofline "
                      r"([\d.]+) ms; fraction ([\d.]+)", out)
        self.assertIsNotNone(m, out)
        self.assertIn("sphere update_geometry (incremental, 256 nodes changed):", out)
        c = box // 2
        x, y, z = np.meshgrid(*(np.arange(box) - c,) * 3, indexing="ij")
        fluid = x * x + y * y + z * z < radius * radius
        links = sum(int(np.sum(fluid & ~np.roll(fluid, [1 - d[0], 1 - d[1], 1 - d[2]], (0, 1, 2))))
                    for d in DIRECTIONS)
        self.assertEqual(int(m.group(1)), int(fluid.sum()))
        self.assertEqual(int(m.group(2)), links)
        step_ms, roofline_ms, fraction = (float(m.group(k)) for k in (3, 4, 5))
        # Printed with 3 decimals (ms) and 2 (fraction): half a unit of the last digit of each,
        # propagated to the ratio.
        ratio = roofline_ms / step_ms
        self.assertAlmostEqual(fraction, ratio,
                               delta=0.005 + ratio * (0.0005 / step_ms + 0.0005 / roofline_ms))


if __name__ == "__main__":
    unittest.main()
