"""The spherical shell lattice and the interface-node rule of our solids, in numpy.

Interface:
    spherical_shell_sites(middle_radius, thickness) -> int array (m, 3)
        The simple-cubic lattice sites (i, j, k) with b <= |r| < a (b = R - h/2, a = R + h/2),
        in the order of solid_solver/src/shell_lattice.cpp (i, then j, then k ascending): a
        site's row is its node id in both solid_solver and prescribed_solid.
    interface_node_ids(sites, middle_radius, thickness, cutoff) -> int array
        The nodes whose reference distance from the centre is at most b + D + 2 (docs/protocol.md:
        only they can come within D of a fluid boundary link while the inner surface moves
        less than 2 lattice spacings).

Used by clients/python/prescribed_solid.py and by the conformance suite (which plays the solid
when it tests a fluid). A solid of your own may choose any interface it likes.
"""
import math

import numpy as np


def spherical_shell_sites(middle_radius, thickness):
    R, h = float(middle_radius), float(thickness)
    if not (math.isfinite(R) and R > 0):
        raise ValueError(f"spherical shell: middle radius R = {R:g} must be positive and finite")
    if not (math.isfinite(h) and 0 < h < 2 * R):
        raise ValueError(f"spherical shell: thickness h = {h:g} must satisfy 0 < h < 2R = "
                         f"{2 * R:g} (inner radius b = R - h/2 = {R - h / 2:g})")
    if not R + h / 2 < 1e4:
        raise ValueError(f"spherical shell: outer radius R + h/2 = {R + h / 2:g} is too large")
    b, a = R - h / 2, R + h / 2
    # Squared radii are exact integers: the membership test has no square-root rounding, exactly
    # as in C++, so both produce the same node set and numbering.
    n = math.ceil(a)
    r = np.arange(-n, n + 1, dtype=np.int64)
    i, j, k = np.meshgrid(r, r, r, indexing="ij")  # C order = the C++ loop order
    r2 = (i * i + j * j + k * k).astype(np.float64)
    inside = (r2 >= b * b) & (r2 < a * a)
    return np.stack([i[inside], j[inside], k[inside]], axis=1)


def interface_node_ids(sites, middle_radius, thickness, cutoff):
    reach = middle_radius - 0.5 * thickness + cutoff + 2.0
    distance = np.sqrt(np.sum(sites * sites, axis=1).astype(np.float64))
    return np.nonzero(distance <= reach)[0].astype(np.int64)
