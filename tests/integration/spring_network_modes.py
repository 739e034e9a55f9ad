"""An independent oracle for the breathing tests: the linear breathing frequency of the exact
spring network the solid solver builds, computed here from the model's definition alone
(paper Sec. II B; docs/scenarios.md for the node rule) with numpy, without any project code.

The model: nodes on the simple-cubic lattice anchored at the shell's centre with
b <= |X| < a (b = R - h/2, a = R + h/2), mass M = rho_s dx^3 each; a linear central spring of
constant k = 2E/5 between every {100} and every {110} neighbour pair in the set, at rest at the
lattice spacing. Linearised about the rest state, the spring i-j adds k n n^T (n the unit bond
vector) to the stiffness, so the equations of motion are M u'' = -K u.

The runs start from the uniform dilation u0 = strain X and record the mean radial displacement
y = (1/N) sum_i X_i/|X_i| . u_i. In the linear limit y(t) = sum_j c_j cos(omega_j t) over the
normal modes. Lanczos on K/M from u0 gives the Ritz pairs that carry u0; the one with the
largest |c_j| is the mode the frequency estimator reports as dominant. Velocity Verlet with
step dt rings at (2/dt) asin(omega dt / 2) instead of omega (exact for a harmonic mode).

The membrane surface correction (shell.surface_correction = MEMBRANE, docs/scenarios.md) is
built here from its definition too: node i's membrane stiffness T_i = sum over its springs of
l^2 (1 - (n . nu_i)^2)^2, nu_i = X_i / |X_i|, its scale s_i = 16 / T_i (16: all 18 springs),
and the spring i-j gets k (s_i + s_j) / 2.
"""
import functools
import math

import numpy as np

# The even (lexicographically positive) {100} and {110} offsets: each bond once.
OFFSETS = np.array([(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, -1, 0), (1, 0, 1),
                    (1, 0, -1), (0, 1, 1), (0, 1, -1)])


def shell_sites(middle_radius, thickness):
    """The lattice sites with b <= |X| < a, compared as exact integer squared radii."""
    b, a = middle_radius - thickness / 2, middle_radius + thickness / 2
    n = math.ceil(a)
    r = np.arange(-n, n + 1)
    i, j, k = np.meshgrid(r, r, r, indexing="ij")
    r2 = i * i + j * j + k * k
    keep = (r2 >= b * b) & (r2 < a * a)
    return np.stack([i[keep], j[keep], k[keep]], axis=1)


def bonds(sites):
    """(first, second, unit vector) of every {100} and {110} pair of sites."""
    lo = sites.min(axis=0) - 1
    extent = sites.max(axis=0) - lo + 2
    grid = -np.ones(tuple(extent), dtype=np.int64)
    grid[tuple((sites - lo).T)] = np.arange(len(sites))
    first, second, unit = [], [], []
    for d in OFFSETS:
        j = grid[tuple((sites + d - lo).T)]
        present = j >= 0
        first.append(np.nonzero(present)[0])
        second.append(j[present])
        unit.append(np.broadcast_to(d / np.linalg.norm(d), (int(present.sum()), 3)))
    return np.concatenate(first), np.concatenate(second), np.concatenate(unit)


def spring_deficit(middle_radius, thickness):
    """1 - (mean springs per node)/9: the surface nodes' missing springs (docs/validation.md)."""
    sites = shell_sites(middle_radius, thickness)
    first, _, _ = bonds(sites)
    return 1.0 - len(first) / len(sites) / 9.0  # a bulk node has 18 springs, 9 of its own


def membrane_scales(lattice):
    """s_i = 16 / T_i of the MEMBRANE surface correction for the sites `lattice` (centre 0)."""
    sites = lattice.astype(float)
    normal = sites / np.linalg.norm(sites, axis=1)[:, None]
    occupied = {tuple(x) for x in lattice.tolist()}
    t = np.zeros(len(sites))
    for d in np.concatenate([OFFSETS, -OFFSETS]):
        present = np.array([(x + d[0], y + d[1], z + d[2]) in occupied
                            for x, y, z in lattice.tolist()])
        l2 = float(d @ d)
        tangential = 1.0 - (normal @ d) ** 2 / l2
        t += present * l2 * tangential ** 2
    return np.where(t > 1e-12 * 16.0, 16.0 / np.maximum(t, 1e-300), 1.0)


@functools.lru_cache(maxsize=None)
def breathing_mode(middle_radius, thickness, young_modulus, density, iterations=100,
                   surface_correction="NONE"):
    """The dominant mode of the mean radial displacement started from a uniform dilation.

    Returns dict(omega, weight, nodes, converged): omega the linear angular frequency of the
    network, weight its share of the signal (|c_j| / sum |c_j|), nodes the node count and
    converged the relative change of omega over the last 10 Lanczos steps (R = 20, h = 6:
    omega converges from 4e-4 at 60 steps, 1e-7 at 80, 4e-10 at 90 to 4e-12 at 100).
    surface_correction "MEMBRANE" scales the springs as in the module comment."""
    assert surface_correction in ("NONE", "MEMBRANE"), surface_correction
    lattice = shell_sites(middle_radius, thickness)
    sites = lattice.astype(float)
    k = 0.4 * young_modulus  # E = 5k / (2 dx), Sec. II B
    m = density              # M = rho_s dx^3
    # The displacement on the site grid, padded by one empty cell on every side, so that every
    # bond is a shift of the grid by one of OFFSETS (slicing, much faster than index lists).
    lo = lattice.min(axis=0) - 1
    cells = tuple(lattice.max(axis=0) - lo + 2)
    where = tuple((lattice - lo).T)
    occupied = np.zeros(cells, dtype=bool)
    occupied[where] = True
    n = np.array(cells)
    here = tuple(slice(1, c - 1) for c in cells)
    shifted = [tuple(slice(1 + e, c - 1 + e) for e, c in zip(d, cells)) for d in OFFSETS]
    present = [occupied[here] & occupied[s] for s in shifted]
    if surface_correction == "MEMBRANE":  # spring constant k (s_i + s_j) / 2 instead of k
        scale = np.zeros(cells)
        scale[where] = membrane_scales(lattice)
        present = [p * 0.5 * (scale[here] + scale[s]) for p, s in zip(present, shifted)]
    units = [d / np.linalg.norm(d) for d in OFFSETS]

    def apply(u):  # (K/M) u = -(spring forces)/M, linearised
        grid = np.zeros((3,) + cells)
        for c in range(3):
            grid[c][where] = u[:, c]
        out = np.zeros_like(grid)
        for s, bond, e in zip(shifted, present, units):
            stretch = sum(e[c] * (grid[c][s] - grid[c][here]) for c in range(3) if e[c] != 0)
            stretch *= (k / m) * bond  # n . (u_j - u_i), times k/M
            for c in range(3):
                if e[c] != 0:  # force on i (towards j) and its reaction on j
                    out[c][here] -= e[c] * stretch
                    out[c][s] += e[c] * stretch
        return np.stack([out[c][where] for c in range(3)], axis=1)

    radial = (sites / np.linalg.norm(sites, axis=1)[:, None]).ravel()
    u0 = sites.ravel()
    q = np.zeros((iterations, u0.size))
    q[0] = u0 / np.linalg.norm(u0)
    alpha, beta = np.zeros(iterations), np.zeros(iterations)
    for it in range(iterations):
        w = apply(q[it].reshape(-1, 3)).ravel()
        alpha[it] = q[it] @ w
        w -= q[:it + 1].T @ (q[:it + 1] @ w)  # full reorthogonalisation
        beta[it] = np.linalg.norm(w)
        if it + 1 < iterations:
            q[it + 1] = w / beta[it]

    def dominant(n):  # the Ritz pair of largest signal weight after n steps
        t = np.diag(alpha[:n]) + np.diag(beta[:n - 1], 1) + np.diag(beta[:n - 1], -1)
        theta, s = np.linalg.eigh(t)
        # Signal weight of each Ritz mode y_j = Q^T s_j: (u0 . y_j)(w . y_j), w = radial / N.
        c = (np.linalg.norm(u0) * s[0, :]) * (s.T @ (q[:n] @ radial)) / len(sites)
        c[theta <= 1e-12 * theta.max()] = 0.0
        j = int(np.argmax(np.abs(c)))
        return math.sqrt(theta[j]), abs(c[j]) / np.sum(np.abs(c))

    omega, weight = dominant(iterations)
    return {"omega": omega, "weight": weight, "nodes": len(sites),
            "converged": abs(dominant(iterations - 10)[0] / omega - 1)}


def verlet_frequency(omega, dt):
    """The angular frequency at which velocity Verlet with step dt rings for a harmonic mode
    of angular frequency omega: cos(omega_d dt) = 1 - (omega dt)^2 / 2."""
    return 2.0 / dt * math.asin(omega * dt / 2.0)
