#pragma once
/// @file independent_appendix_b.hpp
/// Test oracles for Appendix B written from the physics, sharing no code with lbmlsm::analysis:
/// the boundary-value determinants of the radial modes built from std::sph_bessel /
/// std::sph_neumann (libstdc++, not our closed forms), the Lame constants of B15 and
/// c_s = sqrt((lambda + 2 mu)/rho_s), and a plain scan-and-bisect root finder (not Brent, not
/// our scan grid).
#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <vector>

namespace lbmlsm::analysis::oracle {

struct Shell {
  double R, h, E, rho, nu = 0.25;
};

struct Elastic {
  double lambda, mu, modulus, cs;  // modulus = lambda + 2 mu, cs = sqrt(modulus / rho)
};

inline Elastic elastic(const Shell& s) {
  const double lambda = s.E * s.nu / ((1.0 + s.nu) * (1.0 - 2.0 * s.nu));
  const double mu = s.E / (2.0 * (1.0 + s.nu));
  return {lambda, mu, lambda + 2.0 * mu, std::sqrt((lambda + 2.0 * mu) / s.rho)};
}

/// sigma_rr / (modulus k) at radius r for U = j1(k r) (column 0) and U = y1(k r) (column 1):
/// sigma_rr = modulus U' + 2 lambda U / r (B16), with f1'(x) = f0(x) - 2 f1(x)/x.
inline Eigen::RowVector2d traction(double k, double r, const Elastic& e) {
  const double x = k * r;
  const double j1 = std::sph_bessel(1, x), y1 = std::sph_neumann(1, x);
  const double dj1 = std::sph_bessel(0, x) - 2.0 * j1 / x;
  const double dy1 = std::sph_neumann(0, x) - 2.0 * y1 / x;
  const double c = 2.0 * e.lambda / (e.modulus * x);
  return {dj1 + c * j1, dy1 + c * y1};
}

/// Free shell: sigma_rr(a) = sigma_rr(b) = 0; zero at the breathing frequencies (B22, B23).
inline double vacuo_determinant(double omega, const Shell& s) {
  const Elastic e = elastic(s);
  const double k = omega / e.cs;
  Eigen::Matrix2d m;
  m.row(0) = traction(k, s.R + 0.5 * s.h, e);
  m.row(1) = traction(k, s.R - 0.5 * s.h, e);
  return m.determinant();
}

/// Shell filled with an inviscid fluid: P = C j0(k_f r) inside (regular at 0), sigma_rr(a) = 0,
/// sigma_rr(b) = -P(b), and continuity of the radial displacement U(b) = P'(b)/(rho_f omega^2)
/// (Euler's equation). Unknowns (A, B, C / (modulus k)); zero at the roots of B27.
inline double filled_determinant(double omega, const Shell& s, double rho_f, double cf) {
  const Elastic e = elastic(s);
  const double k = omega / e.cs, kf = omega / cf;
  const double a = s.R + 0.5 * s.h, b = s.R - 0.5 * s.h;
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  m.block<1, 2>(0, 0) = traction(k, a, e);
  m.block<1, 2>(1, 0) = traction(k, b, e);
  m(1, 2) = std::sph_bessel(0, kf * b);  // + P(b) / (modulus k)
  m(2, 0) = std::sph_bessel(1, k * b);
  m(2, 1) = std::sph_neumann(1, k * b);
  // U(b) - P'(b)/(rho_f omega^2) = 0 with P' = -C kf j1(kf b).
  m(2, 2) = e.modulus * k * kf * std::sph_bessel(1, kf * b) / (rho_f * omega * omega);
  return m.determinant();
}

/// Thin-shell filled frequency equation, Eq. (B29): [1 - q j0(x)/(x j1(x))] (Omega/Omega_0)^2 = 1,
/// x = omega R / c_f, q = rho_f R/(rho_s h), Omega = omega R / c_s, Omega_0 of Eq. (B25),
/// multiplied by x j1(x) (pole-free).
inline double b29(double omega, const Shell& s, double rho_f, double cf) {
  const double cs = elastic(s).cs;
  const double W = omega * s.R / cs;
  const double W0 = std::sqrt(2.0 * (1.0 + s.nu) * (1.0 - 2.0 * s.nu)) / (1.0 - s.nu);
  const double x = omega * s.R / cf;
  const double q = rho_f * s.R / (s.rho * s.h);
  return (x * std::sph_bessel(1, x) - q * std::sph_bessel(0, x)) * W * W / (W0 * W0) -
         x * std::sph_bessel(1, x);
}

/// The first `count` sign changes of f on (lo, ...) on a uniform grid of `step`, each bisected
/// until the bracket stops shrinking (machine precision). Simple roots only: the grid must be
/// fine enough that no cell holds two roots (the callers' steps are ~1/50 of the root spacing).
inline std::vector<double> roots(const std::function<double(double)>& f, double lo, double step,
                                 int count, int max_cells = 10000000) {
  std::vector<double> out;
  double x0 = lo, f0 = f(lo);
  for (int i = 1; i <= max_cells && static_cast<int>(out.size()) < count; ++i) {
    const double x1 = lo + i * step, f1 = f(x1);
    if ((f0 > 0.0) != (f1 > 0.0)) {
      double a = x0, b = x1, fa = f0;
      for (;;) {
        const double m = 0.5 * (a + b);
        if (m <= a || m >= b) break;
        const double fm = f(m);
        if ((fm > 0.0) == (fa > 0.0)) {
          a = m;
          fa = fm;
        } else {
          b = m;
        }
      }
      out.push_back(0.5 * (a + b));
    }
    x0 = x1;
    f0 = f1;
  }
  return out;
}

}  // namespace lbmlsm::analysis::oracle
