#pragma once
/// @file reference_fluid_lattice.hpp
/// The plain, obviously-correct D3Q19 kernel: the oracle the fast kernel is tested against.
#include <array>
#include <vector>

#include "lbmlsm/fluid/fluid_lattice.hpp"

namespace lbmlsm::fluid {

/// Reference kernel: two full arrays (array of 19-value nodes), a collision pass with the
/// literal formulas of collision.hpp (Eqs. 2–6), then a streaming pass (Eq. 1) to FLUID
/// neighbours and a bounce-back pass over the BoundaryLink list (Eqs. 12, 14, 15). Serial; meant
/// for tests and small checks, not for production runs.
class ReferenceFluidLattice final : public FluidLattice {
 public:
  ReferenceFluidLattice(const Grid& grid, double reference_density,
                        const RelaxationParameters& relaxation);

  const char* kernel_name() const override { return "reference"; }
  void get_distributions(Index node, double* f) const override;
  void set_distributions(Index node, const double* f) override;

 protected:
  void do_step() override;
  void on_geometry_changed() override {}

 private:
  using Node = std::array<double, D3Q19::Q>;
  std::vector<Node> f_;       ///< f_i(r, t), pre-collision
  std::vector<Node> f_post_;  ///< f_i*(r, t), post-collision (scratch)
};

}  // namespace lbmlsm::fluid
