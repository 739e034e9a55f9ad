// The rows of a cell grid that a ball meets, for ShellCoupling's two neighbour searches: the
// node-level one (query_candidates(), shell_coupling_lists.cpp) and the block-level one
// (query_blocks(), shell_coupling_bricks.cpp), which read different arrays of the same cells.
// Internal to fluid_solver/src.
#pragma once
#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace lbmlsm::fluid {

/// Calls visit(first, end) for each row of cells (cells numbered x + d0 (y + d1 z), edge `cs`,
/// the grid from `origin`) that the ball of radius `reach` about p meets: [first, end) are the
/// row's cells whose x-slab meets it, one contiguous run (x within ± w of p, where w is the
/// half chord at the row's nearest y and z). Rows in ascending z, then y. Nothing is visited
/// when the ball misses the grid.
template <class Visit>
inline void for_each_cell_run_in_ball(const double p[3], double reach, const Eigen::Vector3d& origin, double cs,
                                      const std::array<int, 3>& dims, Visit&& visit) {
  const double reach2 = reach * reach;
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    const int d = dims[static_cast<std::size_t>(a)];
    const double l = std::floor((p[a] - reach - origin[a]) / cs);
    const double h = std::floor((p[a] + reach - origin[a]) / cs);
    if (h < 0.0 || l > d - 1) return;
    lo[a] = l < 0.0 ? 0 : static_cast<int>(l);
    hi[a] = h > d - 1 ? d - 1 : static_cast<int>(h);
  }
  // Distance from p[a] to the slab of cell c along axis a (0 inside it).
  const auto gap = [&](int a, int c) {
    const double c0 = origin[a] + cs * c, c1 = c0 + cs;
    return p[a] < c0 ? c0 - p[a] : (p[a] > c1 ? p[a] - c1 : 0.0);
  };
  const int d0 = dims[0], d1 = dims[1];
  for (int cz = lo[2]; cz <= hi[2]; ++cz) {
    const double gz = gap(2, cz), gz2 = gz * gz;
    if (gz2 > reach2) continue;
    for (int cy = lo[1]; cy <= hi[1]; ++cy) {
      const double gy = gap(1, cy), gyz2 = gy * gy + gz2;
      if (gyz2 > reach2) continue;
      const double w = std::sqrt(reach2 - gyz2);
      const double l = std::floor((p[0] - w - origin[0]) / cs);
      const double h = std::floor((p[0] + w - origin[0]) / cs);
      // (Compared before the casts: both stay within [-1, hi + 1].)
      const int a = l < 0.0 ? lo[0] : (l > hi[0] ? hi[0] + 1 : std::max(lo[0], static_cast<int>(l)));
      const int b = h > hi[0] ? hi[0] : (h < 0.0 ? -1 : static_cast<int>(h));
      if (a > b) continue;
      const std::size_t row = static_cast<std::size_t>(d0) *
                              (static_cast<std::size_t>(cy) + static_cast<std::size_t>(d1) * static_cast<std::size_t>(cz));
      visit(row + static_cast<std::size_t>(a), row + static_cast<std::size_t>(b) + 1);
    }
  }
}

}  // namespace lbmlsm::fluid
