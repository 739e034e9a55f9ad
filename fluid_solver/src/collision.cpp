#include "lbmlsm/fluid/collision.hpp"

#include <array>

#include "lbmlsm/fluid/d3q19.hpp"

namespace lbmlsm::fluid {

namespace {
Eigen::Vector3d velocity_vector(int i) {
  const auto& e = D3Q19::e[static_cast<std::size_t>(i)];
  return Eigen::Vector3d(e[0], e[1], e[2]);
}
}  // namespace

Moments moments(const double* f) {
  Moments m;
  for (int i = 0; i < D3Q19::Q; ++i) {
    const Eigen::Vector3d e = velocity_vector(i);
    m.density += f[i];
    m.momentum += f[i] * e;
    m.momentum_flux += f[i] * e * e.transpose();
  }
  return m;
}

void equilibrium(double density, const Eigen::Vector3d& velocity, double* f_eq) {
  const double cs2 = D3Q19::cs2;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d vv = velocity * velocity.transpose();
  for (int i = 0; i < D3Q19::Q; ++i) {
    const Eigen::Vector3d e = velocity_vector(i);
    const Eigen::Matrix3d q = e * e.transpose() - cs2 * I;
    // Eq. (3).
    f_eq[i] = density * D3Q19::a[static_cast<std::size_t>(i)] *
              (1.0 + velocity.dot(e) / cs2 + (vv.cwiseProduct(q)).sum() / (2.0 * cs2 * cs2));
  }
}

void collide(const double* f, const RelaxationParameters& relaxation, double* f_post) {
  const double cs2 = D3Q19::cs2;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Moments m = moments(f);
  const double rho = m.density;
  const Eigen::Vector3d& j = m.momentum;
  const Eigen::Matrix3d rho_vv = j * j.transpose() / rho;
  // Eq. (4): Π^eq = p I + ρvv with p = ρ c_f².
  const Eigen::Matrix3d pi_eq = rho * cs2 * I + rho_vv;
  const Eigen::Matrix3d pi_neq = m.momentum_flux - pi_eq;
  const double trace = pi_neq.trace();
  const Eigen::Matrix3d deviatoric = pi_neq - (trace / 3.0) * I;
  // Eq. (5).
  const Eigen::Matrix3d pi_neq_post = (1.0 + relaxation.lambda) * deviatoric +
                                      (1.0 / 3.0) * (1.0 + relaxation.lambda_bulk) * trace * I;
  const Eigen::Matrix3d s = rho_vv + pi_neq_post;
  std::array<double, D3Q19::Q> out{};
  for (int i = 0; i < D3Q19::Q; ++i) {
    const Eigen::Vector3d e = velocity_vector(i);
    const Eigen::Matrix3d q = e * e.transpose() - cs2 * I;
    // Eq. (6).
    out[static_cast<std::size_t>(i)] =
        D3Q19::a[static_cast<std::size_t>(i)] *
        (rho + j.dot(e) / cs2 + (s.cwiseProduct(q)).sum() / (2.0 * cs2 * cs2));
  }
  for (int i = 0; i < D3Q19::Q; ++i) f_post[i] = out[static_cast<std::size_t>(i)];
}

}  // namespace lbmlsm::fluid
