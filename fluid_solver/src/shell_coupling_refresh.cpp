// ShellCoupling's partial refresh of the Verlet lists (paper Sec. II C, Eqs. 13 and 16).
//
// A link's list holds the blocks with an LSM node within R = D + skin/2 of its midpoint at that
// node's build position b_j. Every node within D of the midpoint now is listed while
// |x_j − b_j| ≤ skin/2 for every node. Nothing needs all nodes to share one build time: when
// some node has moved more than skin/2, it is enough to give new build positions to the nodes
// that moved far (here more than kRebaseShare × skin, so that the others keep at least skin/4
// of their skin) and new lists to the links within R of one of those new positions. A kept list
// may still hold the blocks of a re-based node's old position: extra blocks are beyond D and add
// exactly +0 (shell_coupling_node_groups.cpp), so the results are those of a full rebuild, bit
// for bit, only the work differs.
//
// After the impact's contact (scenarios/impact_hard_filled.textproto) the flattened side of the
// shell rests on the wall: at the Verlet criterion's steps 3 000–23 000 of the 207 412 interface
// nodes have moved more than skin/4, and a full rebuild (≈ 60 ms wall) rebuilt every list
// (docs/performance.md, postcontact round). Above kRefreshShare of the nodes (a rigid motion, a
// breathing shell: all nodes move alike) the full rebuild is kept, with the same lists as before.
//
// Which links: those of a fluid node r with |b_j − r| ≤ R + √2/2 for some re-based j (the
// midpoints are within √2/2 of r). Marked conservatively on a grid of coarse cells (edge
// kRefreshCell): per axis |floor(a/h) − floor(c/h)| ≤ floor(|a − c|/h) + 1, so the cells within
// k = floor((R + √2/2)/h) + 1 of a re-based node's cell (Chebyshev) hold every such r; the
// dilation is separable (three passes over the cells), whatever the number of re-based nodes.
#include <omp.h>

#include <algorithm>
#include <cmath>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace lbmlsm::fluid {

namespace {

// Nodes that moved more than this × skin since their build position get a new one (the others
// keep at least skin/4 before the next refresh). Measured on the Fig. 7 segment (steps
// 1001–1250): 0.125 and 0.35 gave more refreshes or more full rebuilds, no less time.
constexpr double kRebaseShare = 0.25;
// Edge of the coarse cells of the refreshed region, lattice units.
constexpr int kRefreshCell = 2;
// Largest |e_i / 2| of D3Q19, as shell_coupling_lists.cpp, and a margin far above rounding.
constexpr double kHalfDiagonal = 0.70710678118654757;
constexpr double kMargin = 1e-6;

/// out[i] = 1 where some in[j] is set with |j − i| ≤ k, on one line of `count` cells at
/// `stride` (a forward and a backward pass, each counting the cells since the last set one).
void dilate_line(const std::uint8_t* in, std::uint8_t* out, int count, std::size_t stride, int k) {
  int since = k + 1;
  for (int i = 0; i < count; ++i) {
    since = in[static_cast<std::size_t>(i) * stride] != 0 ? 0 : std::min(since + 1, k + 1);
    out[static_cast<std::size_t>(i) * stride] = since <= k ? 1 : 0;
  }
  since = k + 1;
  for (int i = count - 1; i >= 0; --i) {
    since = in[static_cast<std::size_t>(i) * stride] != 0 ? 0 : std::min(since + 1, k + 1);
    if (since <= k) out[static_cast<std::size_t>(i) * stride] = 1;
  }
}

}  // namespace

bool ShellCoupling::select_moved_nodes(const double* positions) {
  const double limit2 = (kRebaseShare * skin_) * (kRebaseShare * skin_);
  moved_.clear();
  for (Index j = 0; j < n_; ++j) {
    const auto k = 3 * static_cast<std::size_t>(j);
    const double ex = positions[k] - built_[k], ey = positions[k + 1] - built_[k + 1];
    const double ez = positions[k + 2] - built_[k + 2];
    if (ex * ex + ey * ey + ez * ez > limit2) moved_.push_back(static_cast<I32>(j));
  }
  if (2 * static_cast<Index>(moved_.size()) > n_) return false;
  // The links that would get new lists (the current links; this step's new links get them in
  // any case): a refresh of many lists costs more per list than a full rebuild (its appends
  // and group unions; measured ≈ 2.4× per list), so above refresh_limit_ of them (0.3; 0.45
  // was no better on the Fig. 7 segment), rebuild.
  mark_refreshed_region(positions);
  std::int64_t near = 0;
  I32 last_node = -1;
  bool last_near = false;
  for (const I32 node : link_node_) {
    if (node != last_node) last_near = near_refreshed_region(node), last_node = node;
    near += last_near ? 1 : 0;
  }
  return static_cast<double>(near) <= refresh_limit_ * static_cast<double>(link_node_.size());
}

void ShellCoupling::rebase_moved_nodes(const double* positions) {
  for (const I32 j : moved_) {
    const auto k = 3 * static_cast<std::size_t>(j);
    built_[k] = positions[k], built_[k + 1] = positions[k + 1], built_[k + 2] = positions[k + 2];
  }
  set_build_positions(built_.data());  // the internal copies and the cell lists
}

void ShellCoupling::mark_refreshed_region(const double* positions) {
  const int h = kRefreshCell;
  const std::array<int, 3> n{grid_.nx(), grid_.ny(), grid_.nz()};
  for (int a = 0; a < 3; ++a)
    refresh_dims_[static_cast<std::size_t>(a)] = (n[static_cast<std::size_t>(a)] + h - 1) / h;
  const int dx = refresh_dims_[0], dy = refresh_dims_[1], dz = refresh_dims_[2];
  const std::size_t cells = static_cast<std::size_t>(dx) * dy * dz;
  refresh_cells_.assign(cells, 0);
  refresh_scratch_.resize(cells);
  const double reach = cutoff_ + 0.5 * skin_ + kHalfDiagonal + kMargin;
  const int k = static_cast<int>(std::floor(reach / h)) + 1;
  const Eigen::Vector3d origin = grid_.origin();
  for (const I32 j : moved_) {
    const auto q = 3 * static_cast<std::size_t>(j);
    int c[3];
    for (int a = 0; a < 3; ++a) {
      // Clamped into the grid: that only brings it closer (per axis) to any fluid node's cell.
      const double f = std::floor((positions[q + static_cast<std::size_t>(a)] - origin[a]) / h);
      c[a] = static_cast<int>(std::clamp(f, 0.0, static_cast<double>(refresh_dims_[static_cast<std::size_t>(a)] - 1)));
    }
    refresh_cells_[static_cast<std::size_t>(c[0]) +
                   static_cast<std::size_t>(dx) * (static_cast<std::size_t>(c[1]) +
                                                   static_cast<std::size_t>(dy) * c[2])] = 1;
  }
  // Separable dilation by k cells: x (into scratch), y (back), z (into scratch), then swap.
  const std::size_t sx = 1, sy = static_cast<std::size_t>(dx), sz = sy * static_cast<std::size_t>(dy);
  std::uint8_t* a = refresh_cells_.data();
  std::uint8_t* b = refresh_scratch_.data();
  for (int z = 0; z < dz; ++z)
    for (int y = 0; y < dy; ++y) {
      const std::size_t base = static_cast<std::size_t>(y) * sy + static_cast<std::size_t>(z) * sz;
      dilate_line(a + base, b + base, dx, sx, k);
    }
  for (int z = 0; z < dz; ++z)
    for (int x = 0; x < dx; ++x) {
      const std::size_t base = static_cast<std::size_t>(x) + static_cast<std::size_t>(z) * sz;
      dilate_line(b + base, a + base, dy, sy, k);
    }
  for (int y = 0; y < dy; ++y)
    for (int x = 0; x < dx; ++x) {
      const std::size_t base = static_cast<std::size_t>(x) + static_cast<std::size_t>(y) * sy;
      dilate_line(a + base, b + base, dz, sz, k);
    }
  refresh_cells_.swap(refresh_scratch_);
}

bool ShellCoupling::near_refreshed_region(Index node) const {
  const int nx = grid_.nx(), ny = grid_.ny();
  const auto v = static_cast<std::int64_t>(node);
  const int x = static_cast<int>(v % nx), y = static_cast<int>((v / nx) % ny);
  const int z = static_cast<int>(v / (std::int64_t{nx} * ny));
  const int h = kRefreshCell;
  return refresh_cells_[static_cast<std::size_t>(x / h) +
                        static_cast<std::size_t>(refresh_dims_[0]) *
                            (static_cast<std::size_t>(y / h) +
                             static_cast<std::size_t>(refresh_dims_[1]) *
                                 static_cast<std::size_t>(z / h))] != 0;
}

}  // namespace lbmlsm::fluid
