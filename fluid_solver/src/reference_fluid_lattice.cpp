#include "lbmlsm/fluid/reference_fluid_lattice.hpp"

#include "lbmlsm/fluid/collision.hpp"

namespace lbmlsm::fluid {

ReferenceFluidLattice::ReferenceFluidLattice(const Grid& grid, double reference_density,
                                             const RelaxationParameters& relaxation)
    : FluidLattice(grid, reference_density, relaxation),
      f_(static_cast<std::size_t>(grid.size())),
      f_post_(static_cast<std::size_t>(grid.size())) {
  Node rest{};
  equilibrium(reference_density, Eigen::Vector3d::Zero(), rest.data());
  for (Node& node : f_) node = rest;
  update_geometry();
}

void ReferenceFluidLattice::get_distributions(Index node, double* f) const {
  check_fluid(node, "get_distributions");
  const Node& n = f_[static_cast<std::size_t>(node)];
  for (int i = 0; i < D3Q19::Q; ++i) f[i] = n[static_cast<std::size_t>(i)];
}

void ReferenceFluidLattice::set_distributions(Index node, const double* f) {
  check_fluid(node, "set_distributions");
  Node& n = f_[static_cast<std::size_t>(node)];
  for (int i = 0; i < D3Q19::Q; ++i) n[static_cast<std::size_t>(i)] = f[i];
}

void ReferenceFluidLattice::do_step() {
  const Index n = grid_.size();
  const double cs2 = D3Q19::cs2;
  const double rho0 = reference_density_;

  // Collision, Eqs. (5)–(6): f* = collide(f) on every fluid node.
  for (Index node = 0; node < n; ++node) {
    if (node_type(node) != NodeType::FLUID) continue;
    const auto k = static_cast<std::size_t>(node);
    collide(f_[k].data(), relaxation_, f_post_[k].data());
  }

  // Free streaming, Eq. (1): f_i(r + e_i, t+1) = f_i*(r, t) where r + e_i is fluid.
  for (Index node = 0; node < n; ++node) {
    if (node_type(node) != NodeType::FLUID) continue;
    for (int i = 0; i < D3Q19::Q; ++i) {
      const Index to = grid_.neighbour(node, i);
      if (node_type(to) != NodeType::FLUID) continue;
      f_[static_cast<std::size_t>(to)][static_cast<std::size_t>(i)] =
          f_post_[static_cast<std::size_t>(node)][static_cast<std::size_t>(i)];
    }
  }

  // Link bounce-back, Eq. (12), and the momentum exchange of Eqs. (14)–(15). Every incoming
  // f_k(r, t+1) that free streaming did not write comes from exactly one link (r, i = opposite(k)).
  for (BoundaryLink& link : links_) {
    const int i = link.direction;
    const auto ui = static_cast<std::size_t>(i);
    const int k = D3Q19::opposite[ui];
    const Eigen::Vector3d e(D3Q19::e[ui][0], D3Q19::e[ui][1], D3Q19::e[ui][2]);
    const double a = D3Q19::a[ui];
    const double f_star = f_post_[static_cast<std::size_t>(link.node)][ui];
    const double e_dot_v = e.dot(link.wall_velocity);
    f_[static_cast<std::size_t>(link.node)][static_cast<std::size_t>(k)] =
        f_star - 2.0 * rho0 * a * e_dot_v / cs2;                                  // Eq. (12)
    const Eigen::Vector3d force = 2.0 * (f_star - rho0 * a * e_dot_v / cs2) * e;  // Eq. (14)
    link.force = force - 2.0 * rho0 * a * e;                                      // Eq. (15)
  }
}

}  // namespace lbmlsm::fluid
