// FluidLattice::reference_fluid_moments(): the plain pass over the box that the kernels' fluid_moments()
// are tested against (FluidMoments documents the summation order both follow).
// Compiled with -ffp-contract=off (CMakeLists.txt), like fast_fluid_moments.cpp: a fused
// multiply-add in |j|² in one file and not in the other would change the last bit.
#include <algorithm>

#include "lbmlsm/fluid/fluid_lattice.hpp"

namespace lbmlsm::fluid {

FluidMoments FluidLattice::fluid_moments() const { return reference_fluid_moments(); }

FluidMoments FluidLattice::reference_fluid_moments() const {
  constexpr Index kBlock = FluidMoments::kBlock;
  const Index size = grid_.size();
  FluidMoments all;
  for (Index begin = 0; begin < size; begin += kBlock) {
    FluidMoments block;
    const Index end = std::min(size, begin + kBlock);
    double f[D3Q19::Q];
    for (Index node = begin; node < end; ++node) {
      if (node_type(node) != NodeType::FLUID) continue;
      get_distributions(node, f);
      // Eq. (2), term by term in order of i (the terms with e_ia = 0 add nothing).
      double rho = 0, jx = 0, jy = 0, jz = 0;
      for (int i = 0; i < D3Q19::Q; ++i) {
        const auto& e = D3Q19::e[static_cast<std::size_t>(i)];
        rho += f[i];
        if (e[0] != 0) jx += e[0] * f[i];
        if (e[1] != 0) jy += e[1] * f[i];
        if (e[2] != 0) jz += e[2] * f[i];
      }
      block.add_node(node, rho, jx, jy, jz);
    }
    all.add_block(block);
  }
  return all;
}

}  // namespace lbmlsm::fluid
