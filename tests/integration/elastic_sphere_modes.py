"""An independent check of the breathing-mode theory (paper Appendix B) in numpy: the radial
modes of a thick elastic spherical shell (b <= r <= a, Poisson ratio 1/4), in vacuo or filled
with an inviscid fluid, as the boundary-value problem itself rather than the project's
frequency equations (B23, B27) and root finders.

Shell: u(r) = B j1(k r) + C y1(k r), k = omega / c_s, radial stress
sigma_rr = (lambda + 2 mu) u' + 2 lambda u / r = mu (3 u' + 2 u / r) for lambda = mu, with
rho_s c_s^2 = lambda + 2 mu = 3 mu. Fluid: pressure P j0(kappa r), kappa = omega / c_f, radial
displacement xi = -P kappa j1(kappa r) / (rho_f omega^2). Boundary conditions: sigma_rr(a) = 0;
in vacuo sigma_rr(b) = 0, filled sigma_rr(b) = -p(b) and u(b) = xi(b).

`boundary_residual` is the smallest singular value of the (column-normalised) boundary matrix:
~1e-13 at a root, O(1e-2) when omega is 1 % off. `bulk_damping_slope` is the damping rate per
unit bulk viscosity of the filled mode: the mode's time-averaged bulk-viscous dissipation
(1/2) eta_B int (div v)^2 dV over twice its energy, int rho |v|^2 dV (fluid and shell), for
an amplitude v(r) cos(omega t); this is how the paper's Fig. 5 damping grows with eta_B.
"""
import numpy as np


def _j0(x):
    return np.sin(x) / x


def _j1(x):
    return np.sin(x) / x**2 - np.cos(x) / x


def _y1(x):
    return -np.cos(x) / x**2 - np.sin(x) / x


def _j1_prime(x):  # d/dx j1 = j0 - 2 j1 / x
    return _j0(x) - 2 * _j1(x) / x


def _y1_prime(x):  # d/dx y1 = y0 - 2 y1 / x, y0 = -cos x / x
    return -np.cos(x) / x - 2 * _y1(x) / x


def _matrix(omega, radius, thickness, c_s, rho_s, rho_f, c_f):
    a, b = radius + thickness / 2, radius - thickness / 2
    k = omega / c_s
    mu = rho_s * c_s**2 / 3

    def stress(r):  # sigma_rr of the j1 and y1 solutions at r
        return [mu * (3 * k * _j1_prime(k * r) + 2 * _j1(k * r) / r),
                mu * (3 * k * _y1_prime(k * r) + 2 * _y1(k * r) / r)]

    if rho_f is None:
        return np.array([stress(a), stress(b)])
    kappa = omega / c_f
    return np.array([stress(a) + [0.0],
                     stress(b) + [_j0(kappa * b)],
                     [_j1(k * b), _y1(k * b), kappa * _j1(kappa * b) / (rho_f * omega**2)]])


def boundary_residual(omega, radius, thickness, c_s, rho_s, rho_f=None, c_f=None):
    """Smallest singular value of the boundary matrix with unit columns (0 at a mode)."""
    m = _matrix(omega, radius, thickness, c_s, rho_s, rho_f, c_f)
    m = m / np.linalg.norm(m, axis=0)
    return np.linalg.svd(m, compute_uv=False)[-1]


def bulk_damping_slope(omega, radius, thickness, c_s, rho_s, rho_f, c_f, points=20001):
    """d(damping rate)/d(eta_B) of the filled mode at the root omega."""
    a, b = radius + thickness / 2, radius - thickness / 2
    _, _, vt = np.linalg.svd(_matrix(omega, radius, thickness, c_s, rho_s, rho_f, c_f))
    B, C, P = vt[-1]
    k, kappa = omega / c_s, omega / c_f
    rf = np.linspace(b * 1e-6, b, points)
    v = omega * (-P * kappa * _j1(kappa * rf) / (rho_f * omega**2))
    div = -P * kappa**2 * _j0(kappa * rf) / (rho_f * omega)  # (1/r^2) d(r^2 v)/dr
    rs = np.linspace(b, a, points)
    vs = omega * (B * _j1(k * rs) + C * _y1(k * rs))

    def integral(r, f):
        return np.trapz(f * 4 * np.pi * r**2, r)

    energy = rho_f * integral(rf, v**2) + rho_s * integral(rs, vs**2)
    return integral(rf, div**2) / (2 * energy)
