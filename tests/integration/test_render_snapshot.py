"""The equivalent strain in the field output and the snapshot renderer (issue 10, Figs. 7/10).

One small fluid-filled run (R = 10, h = 4, 20 steps, snapshots every 10) through the real
processes, then:

- fields_solid.h5 holds u_eq [N] in every snapshot (N = the plan's node count), listed in the
  XDMF index for ParaView. At step 0 the shell is the scene's uniform radial strain,
  x = C + (1 + e)(X - C), an affine map, so every node's fitted F is (1 + e) I and
  u_eq = sqrt(2) (e + e^2/2) (Green-Lagrange, Sec. III B) exactly; the file stores float32, so the
  tolerance is 2 float32 ulps (relative 2.4e-7).
- `lbmlsm render` writes a PNG of non-trivial content, and the largest u_eq it prints for each
  panel equals the HDF5 maximum of that snapshot bit for bit (printed to 9 digits: a float32
  round trip); --step picks the nearest snapshot; a run without fluid output renders without
  arrows; a directory without fields is refused with the reason.
"""
import os
import re
import shutil
import unittest
import xml.etree.ElementTree as ET

import h5py
import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, scratch, summary

STRAIN = 0.01
SCENE = (f"steps: 20 shell {{ middle_radius: 10 thickness: 4 initial_radial_strain: {STRAIN} }} "
         "output { fields_every: 10 }")


def printed_maxima(stdout):
    return {int(step): float(value) for value, step in
            re.findall(r"max u_eq = (\S+) \(step (\d+),", stdout)}


class RenderSnapshot(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("render-snapshot")
        cls.result = lbmlsm("run", f"{SCENARIOS}/breathing_filled.textproto", "--out", cls.out,
                            "--quiet", "--set", SCENE)
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)

    def setUp(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)

    def snapshots(self):
        with h5py.File(os.path.join(self.out, "fields_solid.h5"), "r") as f:
            return {int(g.split("_")[1]): {k: f[g][k][:] for k in f[g]} for g in f}

    def test_u_eq_in_the_field_output(self):
        nodes = summary(self.out)["plan"]["solid_solver"]["node_count"]
        snapshots = self.snapshots()
        self.assertEqual(sorted(snapshots), [0, 10, 20])
        for step, data in snapshots.items():
            self.assertEqual(data["u_eq"].shape, (nodes,), f"step {step}")
            self.assertEqual(data["u_eq"].dtype, np.float32)
            self.assertTrue(np.all(np.isfinite(data["u_eq"])), f"step {step}")
        # The XDMF index lists u_eq as a node scalar of every snapshot.
        grids = [g for g in ET.parse(os.path.join(self.out, "fields_solid.xmf")).iter("Grid")
                 if g.get("GridType") == "Uniform"]
        self.assertEqual(len(grids), 3)
        for g in grids:
            names = {a.get("Name"): a for a in g.iter("Attribute")}
            self.assertIn("u_eq", names)
            self.assertEqual(names["u_eq"].get("AttributeType"), "Scalar")
            self.assertEqual(names["u_eq"].find("DataItem").get("Dimensions"), str(nodes))
        # Step 0: uniform dilatation by 1 + e, u_eq = sqrt(2) (e + e^2/2) on every node.
        expected = np.sqrt(2.0) * (STRAIN + STRAIN ** 2 / 2)
        u0 = snapshots[0]["u_eq"].astype(np.float64)
        np.testing.assert_allclose(u0, expected, rtol=2 * 2.0 ** -23, atol=0)
        # Later the shell rings: the strain is no longer uniform (the field is not a constant).
        self.assertGreater(np.ptp(snapshots[10]["u_eq"]), 0.1 * expected)

    def test_renderer_png_and_maxima(self):
        png = os.path.join(self.out, "render.png")
        r = lbmlsm("render", self.out, "--step", "0", "7", "--arrow-scale", "200", "--out", png)
        self.assertEqual(r.returncode, 0, r.stderr)
        maxima = printed_maxima(r.stdout)
        self.assertEqual(sorted(maxima), [0, 10])  # step 7: the nearest snapshot is 10
        snapshots = self.snapshots()
        for step, value in maxima.items():
            self.assertEqual(np.float32(value), snapshots[step]["u_eq"].max(), f"step {step}")
        with open(png, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertGreater(os.path.getsize(png), 30_000)
        import matplotlib.image
        image = matplotlib.image.imread(png)[:, :, :3]
        # Two panels and a colour bar: wider than high; most of it is not background, and it
        # has many colours (the strain map), including the red of the fluid arrows.
        self.assertGreater(image.shape[1], 1.8 * image.shape[0])
        drawn = np.any(image < 0.95, axis=2).mean()
        self.assertGreater(drawn, 0.1)
        colours = len(np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0))
        self.assertGreater(colours, 200)
        red = (image[:, :, 0] > 0.9) & (image[:, :, 1] < 0.1) & (image[:, :, 2] < 0.1)
        self.assertGreater(red.sum(), 50)

    def test_renderer_without_fluid_and_without_fields(self):
        solid_only = scratch("render-solid-only")
        for name in ("fields_solid.h5", "fields_solid.xmf"):
            shutil.copy(os.path.join(self.out, name), solid_only)
        png = os.path.join(solid_only, "solid.png")
        r = lbmlsm("render", solid_only, "--step", "20", "--out", png)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(np.float32(printed_maxima(r.stdout)[20]),
                         self.snapshots()[20]["u_eq"].max())
        self.assertGreater(os.path.getsize(png), 10_000)
        empty = scratch("render-empty")
        r = lbmlsm("render", empty, "--out", os.path.join(empty, "x.png"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("fields_every", r.stderr)


if __name__ == "__main__":
    unittest.main()
