// Compiled with -ffp-contract=off (fluid_solver/CMakeLists.txt): the squared distances of
// Eqs. (13) and (16) must be bit-identical wherever they are computed, so that the two passes
// agree on which LSM nodes lie within D (an FMA in one place and not in the other could flip a
// borderline node and break Σ weights = 1).
#include "lbmlsm/fluid/shell_coupling.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/d3q19.hpp"

namespace lbmlsm::fluid {

namespace {

constexpr int Q = D3Q19::Q;
// Below these sizes the loops run on one thread (OpenMP start-up would dominate).
constexpr std::int64_t kParallelLinks = 1024;
constexpr std::int64_t kParallelNodes = 4096;
// Largest |e_i / 2| of D3Q19: a link midpoint lies within this distance of its fluid node.
constexpr double kHalfDiagonal = 0.70710678118654757;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Blocks of kMaxLanes LSM nodes pad the node arrays (the widest block of any mapping path).
constexpr std::size_t kMaxLanes = 8;

}  // namespace

ShellCoupling::ShellCoupling(FluidLattice& lattice, std::vector<double> reference_positions,
                             double cutoff, const Eigen::Vector3d& interior_point, double skin)
    : lattice_(lattice),
      grid_(lattice.grid()),
      reference_(std::move(reference_positions)),
      cutoff_(cutoff),
      cutoff2_(cutoff * cutoff),
      skin_(skin),
      interior_(interior_point) {
  LBMLSM_CHECK(!reference_.empty() && reference_.size() % 3 == 0,
               "ShellCoupling: the reference positions must be 3n values with n >= 1, got "
                   << reference_.size() << " values");
  LBMLSM_CHECK(reference_.size() / 3 < static_cast<std::size_t>(std::numeric_limits<I32>::max()),
               "ShellCoupling: " << reference_.size() / 3
                                 << " interface nodes exceed the 32-bit node index");
  LBMLSM_CHECK(grid_.size() * Q < std::numeric_limits<I32>::max(),
               "ShellCoupling: the lattice of " << grid_.size()
                                                << " nodes exceeds the 32-bit link index");
  for (double v : reference_) {
    LBMLSM_CHECK(std::isfinite(v), "ShellCoupling: a reference position is not finite");
  }
  LBMLSM_CHECK(std::isfinite(cutoff) && cutoff > 0.0,
               "ShellCoupling: the cutoff D = " << cutoff << " must be positive (Eqs. 13, 16)");
  LBMLSM_CHECK(std::isfinite(skin) && skin > 0.0,
               "ShellCoupling: the Verlet skin = " << skin << " must be positive");
  LBMLSM_CHECK(interior_point.allFinite(), "ShellCoupling: the interior point is not finite");
  n_ = static_cast<Index>(reference_.size() / 3);
  const auto n = static_cast<std::size_t>(n_);
  const std::size_t padded = (n + kMaxLanes - 1) / kMaxLanes * kMaxLanes;
  for (auto* v : {&bx_, &by_, &bz_}) v->assign(padded, kInf);
  for (auto* v : {&fx_, &fy_, &fz_}) v->assign(padded, 0.0);
  built_.assign(3 * n, 0.0);
  arrange_nodes();  // internal order and vector slots of the default MappingPath
  cover_key_.assign(n, 0);
  cover_count_.assign(static_cast<std::size_t>(grid_.size()), 0);
  thread_blocks_.resize(static_cast<std::size_t>(std::max(1, omp_get_max_threads())));
}

void ShellCoupling::load(const double* positions, const double* velocities) {
  LBMLSM_CHECK(positions != nullptr, "ShellCoupling: null positions");
  const std::int64_t n = n_;
  const std::size_t lanes = lanes_;
  double* pos = pos4_.data();
  double* vel = vel4_.data();
  std::int64_t bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const std::int64_t c = order_[u];  // the caller's index
    const std::size_t slot = static_cast<std::size_t>(slot_[u]);
    const std::size_t q = 3 * lanes * (slot / lanes) + slot % lanes;
    pos[q] = positions[3 * c];
    pos[q + lanes] = positions[3 * c + 1];
    pos[q + 2 * lanes] = positions[3 * c + 2];
    if (velocities != nullptr) {
      const double vx = velocities[3 * c], vy = velocities[3 * c + 1], vz = velocities[3 * c + 2];
      if (!(std::isfinite(vx) && std::isfinite(vy) && std::isfinite(vz))) ++bad;
      vel[q] = vx;
      vel[q + lanes] = vy;
      vel[q + 2 * lanes] = vz;
    } else {
      vel[q] = vel[q + lanes] = vel[q + 2 * lanes] = 0.0;
    }
  }
  LBMLSM_CHECK(bad == 0, "ShellCoupling: " << bad << " interface nodes have non-finite velocities");
}

// ---- coverage (√3/2 test) and the Verlet displacement ------------------------------------------
// scan_positions(): shell_coupling_scan.cpp.

void ShellCoupling::apply_coverage_changes() {
  // Serial: the old corners of each changed LSM node lose its count, the new ones gain it; the
  // counts commute, so the result does not depend on the order.
  const std::uint64_t gx = static_cast<std::uint64_t>(grid_.nx()) + 2;
  const std::uint64_t gy = static_cast<std::uint64_t>(grid_.ny()) + 2;
  const auto corner = [&](std::uint64_t key, int k) {
    const std::uint64_t c = key >> 8;
    const auto x = static_cast<int>(c % gx) - 1, y = static_cast<int>((c / gx) % gy) - 1;
    const auto z = static_cast<int>(c / (gx * gy)) - 1;
    return grid_.index(x + (k & 1), y + ((k >> 1) & 1), z + (k >> 2));
  };
  for (const std::vector<CoverChange>& changes : cover_changes_) {
    for (const CoverChange& change : changes) {
      std::uint64_t& key = cover_key_[static_cast<std::size_t>(change.node)];
      for (int k = 0; k < 8; ++k) {
        if (key & (std::uint64_t{1} << k)) {
          const Index node = corner(key, k);
          auto& count = cover_count_[static_cast<std::size_t>(node)];
          LBMLSM_ASSERT(count > 0);
          if (--count == 0) touched_.push_back(node);
        }
      }
      for (int k = 0; k < 8; ++k) {
        if (change.key & (std::uint64_t{1} << k)) {
          const Index node = corner(change.key, k);
          auto& count = cover_count_[static_cast<std::size_t>(node)];
          LBMLSM_CHECK(count < std::numeric_limits<std::uint16_t>::max(),
                       "ShellCoupling: more than 65534 LSM nodes within sqrt(3)/2 of LBM node "
                           << node);
          if (count++ == 0) touched_.push_back(node);
        }
      }
      key = change.key;
    }
  }
}

void ShellCoupling::set_build_positions(const double* positions) {
  const std::int64_t n = n_;
  std::copy(positions, positions + 3 * n, built_.begin());
#pragma omp parallel for schedule(static) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const std::int64_t c = order_[u];
    bx_[u] = positions[3 * c];
    by_[u] = positions[3 * c + 1];
    bz_[u] = positions[3 * c + 2];
  }
  build_cell_list();
}

// ---- cell list and point queries -------------------------------------------------------------

void ShellCoupling::build_cell_list() {
  const auto n = static_cast<std::size_t>(n_);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  for (std::size_t j = 0; j < n; ++j) {
    const Eigen::Vector3d b(bx_[j], by_[j], bz_[j]);
    lo = lo.cwiseMin(b);
    hi = hi.cwiseMax(b);
  }
  // Cell edge ≥ D + skin ≥ any query radius, so a query visits at most 3 cells per axis; larger
  // cells if the LSM nodes are spread so far apart that the cells would outnumber them.
  cell_size_ = cutoff_ + skin_;
  const double max_cells = 8.0 * static_cast<double>(n) + 64.0;
  while (true) {
    double cells = 1.0;
    for (int a = 0; a < 3; ++a) cells *= std::floor((hi[a] - lo[a]) / cell_size_) + 1.0;
    if (cells <= max_cells) break;
    cell_size_ *= 1.5;
  }
  cell_origin_ = lo;
  for (int a = 0; a < 3; ++a)
    cell_dims_[static_cast<std::size_t>(a)] =
        static_cast<int>(std::floor((hi[a] - lo[a]) / cell_size_)) + 1;
  const std::size_t cells = static_cast<std::size_t>(cell_dims_[0]) *
                            static_cast<std::size_t>(cell_dims_[1]) *
                            static_cast<std::size_t>(cell_dims_[2]);
  const auto cell_of = [&](std::size_t j) {
    const double b[3] = {bx_[j], by_[j], bz_[j]};
    std::size_t index = 0;
    for (int a = 2; a >= 0; --a) {
      const int d = cell_dims_[static_cast<std::size_t>(a)];
      const int c = std::clamp(static_cast<int>((b[a] - cell_origin_[a]) / cell_size_), 0, d - 1);
      index = index * static_cast<std::size_t>(d) + static_cast<std::size_t>(c);
    }
    return index;
  };
  cell_start_.assign(cells + 1, 0);
  for (std::size_t j = 0; j < n; ++j) ++cell_start_[cell_of(j) + 1];
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_nodes_.resize(n);
  std::vector<I32> cursor(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t j = 0; j < n; ++j) {
    cell_nodes_[static_cast<std::size_t>(cursor[cell_of(j)]++)] = static_cast<I32>(j);
  }
}

void ShellCoupling::query_candidates(double x, double y, double z, double radius,
                                     std::vector<I32>& out) const {
  out.clear();
  const double p[3] = {x, y, z};
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    const int d = cell_dims_[static_cast<std::size_t>(a)];
    const double l = std::floor((p[a] - radius - cell_origin_[a]) / cell_size_);
    const double h = std::floor((p[a] + radius - cell_origin_[a]) / cell_size_);
    if (h < 0.0 || l > d - 1) return;
    lo[a] = l < 0.0 ? 0 : static_cast<int>(l);
    hi[a] = h > d - 1 ? d - 1 : static_cast<int>(h);
  }
  const double r2 = radius * radius;
  for (int cz = lo[2]; cz <= hi[2]; ++cz) {
    for (int cy = lo[1]; cy <= hi[1]; ++cy) {
      for (int cx = lo[0]; cx <= hi[0]; ++cx) {
        const std::size_t c =
            static_cast<std::size_t>(cx) +
            static_cast<std::size_t>(cell_dims_[0]) *
                (static_cast<std::size_t>(cy) +
                 static_cast<std::size_t>(cell_dims_[1]) * static_cast<std::size_t>(cz));
        for (I32 k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
          const auto j = static_cast<std::size_t>(cell_nodes_[static_cast<std::size_t>(k)]);
          const double dx = bx_[j] - x, dy = by_[j] - y, dz = bz_[j] - z;
          if (dx * dx + dy * dy + dz * dz <= r2) out.push_back(static_cast<I32>(j));
        }
      }
    }
  }
  sort_candidates(out);
}

void ShellCoupling::sort_candidates(std::vector<I32>& v) {
  // The candidates of one ball are distinct indices in a range a few times their number (the
  // internal order is spatial): a bitmap of that range gives the ascending order in O(range/64 +
  // count), where a comparison sort of ~800 indices took most of a list build.
  if (v.size() < 32) {
    std::sort(v.begin(), v.end());
    return;
  }
  const auto [lo_it, hi_it] = std::minmax_element(v.begin(), v.end());
  const I32 lo = *lo_it;
  const auto range = static_cast<std::size_t>(*hi_it - lo) + 1;
  if (range > 64 * v.size()) {
    std::sort(v.begin(), v.end());
    return;
  }
  thread_local std::vector<std::uint64_t> bits;
  bits.assign((range + 63) / 64, 0);
  for (const I32 j : v) {
    const auto k = static_cast<std::size_t>(j - lo);
    bits[k / 64] |= std::uint64_t{1} << (k % 64);
  }
  std::size_t w = 0;
  for (std::size_t word = 0; word < bits.size(); ++word) {
    for (std::uint64_t b = bits[word]; b != 0; b &= b - 1)
      v[w++] = lo + static_cast<I32>(64 * word + static_cast<std::size_t>(__builtin_ctzll(b)));
  }
  LBMLSM_ASSERT(w == v.size());  // distinct indices
}

Eigen::Vector3d ShellCoupling::eq13_at(double x, double y, double z, bool* found) const {
  // Candidates from the build positions within D + skin/2: every node within D now is among
  // them while no node moved more than skin/2 since the build (prepare_step() guarantees it).
  thread_local std::vector<I32> candidates;
  query_candidates(x, y, z, cutoff_ + 0.5 * skin_, candidates);
  double s = 0.0, vx = 0.0, vy = 0.0, vz = 0.0;
  const std::size_t lanes = lanes_;
  for (const I32 jj : candidates) {
    const auto slot = static_cast<std::size_t>(slot_[static_cast<std::size_t>(jj)]);
    const std::size_t q = 3 * lanes * (slot / lanes) + slot % lanes;  // as load() stores it
    const double dx = pos4_[q] - x, dy = pos4_[q + lanes] - y, dz = pos4_[q + 2 * lanes] - z;
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 <= cutoff2_) {
      const double w = 1.0 / d2;  // Eq. (13)
      s += w;
      vx += w * vel4_[q];
      vy += w * vel4_[q + lanes];
      vz += w * vel4_[q + 2 * lanes];
    }
  }
  if (found != nullptr) *found = s > 0.0;
  if (!(s > 0.0)) return Eigen::Vector3d::Zero();
  return Eigen::Vector3d(vx / s, vy / s, vz / s);
}

Eigen::Vector3d ShellCoupling::wall_velocity_at(const Eigen::Vector3d& point, bool* found) const {
  LBMLSM_CHECK(initialized_, "ShellCoupling::wall_velocity_at(): call initialize() first");
  return eq13_at(point.x(), point.y(), point.z(), found);
}

// ---- initial classification ----------------------------------------------------------------------

void ShellCoupling::initialize(const double* positions) {
  std::fill(cover_count_.begin(), cover_count_.end(), std::uint16_t{0});
  std::fill(cover_key_.begin(), cover_key_.end(), std::uint64_t{0});
  scan_positions(positions);
  load(positions, nullptr);
  touched_.clear();
  apply_coverage_changes();
  touched_.clear();

  // Flood fill of the uncovered nodes from the interior point, 18-connected (D3Q19 streaming),
  // without periodic wrapping: reaching a face means the shell does not enclose the fluid.
  const int nx = grid_.nx(), ny = grid_.ny(), nz = grid_.nz();
  const Eigen::Vector3d seed_pos = interior_ - grid_.origin();
  const int sx = static_cast<int>(std::lround(seed_pos.x()));
  const int sy = static_cast<int>(std::lround(seed_pos.y()));
  const int sz = static_cast<int>(std::lround(seed_pos.z()));
  LBMLSM_CHECK(sx >= 0 && sx < nx && sy >= 0 && sy < ny && sz >= 0 && sz < nz,
               "ShellCoupling: the interior point (" << interior_.transpose()
                                                     << ") lies outside the fluid box");
  const Index seed = grid_.index(sx, sy, sz);
  LBMLSM_CHECK(!covered(seed), "ShellCoupling: the fluid region is empty: the interior point ("
                                   << interior_.transpose()
                                   << ") lies within sqrt(3)/2 of an interface LSM node");
  std::vector<std::uint8_t> inside(static_cast<std::size_t>(grid_.size()), 0);
  std::vector<Index> queue{seed};
  inside[static_cast<std::size_t>(seed)] = 1;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const Index node = queue[head];
    const auto c = grid_.coordinates(node);
    LBMLSM_CHECK(c[0] > 0 && c[0] < nx - 1 && c[1] > 0 && c[1] < ny - 1 && c[2] > 0 &&
                     c[2] < nz - 1,
                 "ShellCoupling: the fluid region grown from the interior point ("
                     << interior_.transpose() << ") reaches the box face at LBM node (" << c[0]
                     << ", " << c[1] << ", " << c[2]
                     << "): the shell of interface nodes does not enclose it (a hole wider than "
                        "the sqrt(3)/2 coverage, or a shell not inside the box)");
    for (int i = 1; i < Q; ++i) {
      const auto& e = D3Q19::e[static_cast<std::size_t>(i)];
      const Index nb = grid_.index(c[0] + e[0], c[1] + e[1], c[2] + e[2]);
      auto& flag = inside[static_cast<std::size_t>(nb)];
      if (flag || covered(nb)) continue;
      flag = 1;
      queue.push_back(nb);
    }
  }
  for (Index node = 0; node < grid_.size(); ++node) {
    const NodeType type = covered(node)                          ? NodeType::SOLID
                          : inside[static_cast<std::size_t>(node)] ? NodeType::FLUID
                                                                   : NodeType::INACTIVE;
    lattice_.set_node_type(node, type);
  }
  lattice_.update_geometry(FluidLattice::GeometryUpdate::Full);

  set_build_positions(positions);
  rebuild_lists();
  initialized_ = true;
  CouplingStepReport unused;
  link_pass(unused);  // weight sums and unmapped links (velocities are zero)
  prepared_ = false;
}

// ---- Verlet lists ------------------------------------------------------------------------------

void ShellCoupling::append_lists(const std::vector<std::int64_t>& which) {
  // Lists for the links `which` (ascending), appended to blocks_. Consecutive links of one fluid
  // node form a group: one cell-list query per group (radius + √2/2 around the node), then a
  // filter per link. Groups are split into contiguous blocks, one per thread, and the threads'
  // blocks appended in order: blocks_ is the same for any thread count.
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  group_begin_.clear();
  for (std::size_t k = 0; k < which.size(); ++k) {
    if (k == 0 || links[static_cast<std::size_t>(which[k])].node !=
                      links[static_cast<std::size_t>(which[k - 1])].node)
      group_begin_.push_back(static_cast<std::int64_t>(k));
  }
  group_begin_.push_back(static_cast<std::int64_t>(which.size()));
  const auto groups = static_cast<std::int64_t>(group_begin_.size()) - 1;
  const double radius = cutoff_ + 0.5 * skin_;
  const double r2 = radius * radius;
  const int threads = groups > 64 ? std::max(1, omp_get_max_threads()) : 1;
  if (static_cast<int>(thread_blocks_.size()) < threads)
    thread_blocks_.resize(static_cast<std::size_t>(threads));
  const std::size_t start = blocks_.size();
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const std::int64_t g0 = groups * t / nt, g1 = groups * (t + 1) / nt;
    std::vector<I32>& blocks = thread_blocks_[static_cast<std::size_t>(t)];
    blocks.clear();
    std::vector<I32> candidates, block_of;
    std::vector<double> cx, cy, cz;
    std::vector<std::uint8_t> keep;
    const auto lanes = static_cast<I32>(lanes_);
    for (std::int64_t g = g0; g < g1; ++g) {
      const std::int64_t k0 = group_begin_[static_cast<std::size_t>(g)];
      const std::int64_t k1 = group_begin_[static_cast<std::size_t>(g + 1)];
      const Eigen::Vector3d r =
          grid_.position(links[static_cast<std::size_t>(which[static_cast<std::size_t>(k0)])].node);
      query_candidates(r.x(), r.y(), r.z(), radius + kHalfDiagonal, candidates);
      // The group's candidates gathered once (build positions, vector block), so that each
      // link's filter is a contiguous vector loop.
      const std::size_t m = candidates.size();
      cx.resize(m), cy.resize(m), cz.resize(m), block_of.resize(m), keep.resize(m);
      for (std::size_t c = 0; c < m; ++c) {
        const auto j = static_cast<std::size_t>(candidates[c]);
        cx[c] = bx_[j], cy[c] = by_[j], cz[c] = bz_[j];
        block_of[c] = slot_[j] / lanes;
      }
      for (std::int64_t k = k0; k < k1; ++k) {
        const auto u = static_cast<std::size_t>(which[static_cast<std::size_t>(k)]);
        const Eigen::Vector3d& mid = links[u].midpoint;
        const double mx = mid.x(), my = mid.y(), mz = mid.z();
        I32 kept = 0;
#pragma omp simd reduction(+ : kept)
        for (std::size_t c = 0; c < m; ++c) {
          const double dx = cx[c] - mx, dy = cy[c] - my, dz = cz[c] - mz;
          const bool in = dx * dx + dy * dy + dz * dz <= r2;
          keep[c] = in;
          kept += in;
        }
        // The aligned blocks of lanes_ internal indices that hold a kept candidate, ascending.
        // The other nodes of a block are more than D + skin/2 from the midpoint at the build,
        // hence more than D now: they contribute +0, exactly like the candidates beyond D.
        block_offset_[u] = static_cast<std::int64_t>(blocks.size());
        I32 count = 0;
        for (std::size_t c = 0; c < m; ++c) {
          if (!keep[c] || (count > 0 && blocks.back() == block_of[c])) continue;
          blocks.push_back(block_of[c]);
          ++count;
        }
        block_count_[u] = count;
        candidate_count_[u] = kept;
      }
    }
#pragma omp barrier
#pragma omp single
    {
      std::size_t total = start;
      for (int k = 0; k < nt; ++k) total += thread_blocks_[static_cast<std::size_t>(k)].size();
      blocks_.resize(total);
    }
    std::size_t base = start;
    for (int k = 0; k < t; ++k) base += thread_blocks_[static_cast<std::size_t>(k)].size();
    std::copy(blocks.begin(), blocks.end(), blocks_.begin() + static_cast<std::ptrdiff_t>(base));
    const std::int64_t k0 = group_begin_[static_cast<std::size_t>(g0)];
    const std::int64_t k1 = group_begin_[static_cast<std::size_t>(g1)];
    for (std::int64_t k = k0; k < k1; ++k)
      block_offset_[static_cast<std::size_t>(which[static_cast<std::size_t>(k)])] +=
          static_cast<std::int64_t>(base);
  }
}

void ShellCoupling::rebuild_lists() {
  // Build positions and the cell list are current (the caller copied them).
  const auto L = static_cast<std::int64_t>(lattice_.boundary_links().size());
  block_offset_.resize(static_cast<std::size_t>(L));
  block_count_.resize(static_cast<std::size_t>(L));
  candidate_count_.resize(static_cast<std::size_t>(L));
  which_.resize(static_cast<std::size_t>(L));
  std::iota(which_.begin(), which_.end(), std::int64_t{0});
  blocks_.clear();
  append_lists(which_);
  live_blocks_ = static_cast<std::int64_t>(blocks_.size());
  if (path_ == MappingPath::PerNode) build_groups(true);
  partition_nodes();
  ++list_rebuilds_;
}

std::int64_t ShellCoupling::update_lists_for_new_links() {
  const std::vector<Index>& origins = lattice_.link_origins();
  std::swap(old_block_offset_, block_offset_);
  std::swap(old_block_count_, block_count_);
  std::swap(old_candidate_count_, candidate_count_);
  const auto L = static_cast<std::int64_t>(origins.size());
  block_offset_.resize(static_cast<std::size_t>(L));
  block_count_.resize(static_cast<std::size_t>(L));
  candidate_count_.resize(static_cast<std::size_t>(L));
  which_.clear();
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    const Index origin = origins[u];
    if (origin >= 0) {  // same (node, direction), same midpoint: the list stays valid
      const auto o = static_cast<std::size_t>(origin);
      block_offset_[u] = old_block_offset_[o];
      block_count_[u] = old_block_count_[o];
      candidate_count_[u] = old_candidate_count_[o];
    } else {
      which_.push_back(b);
    }
  }
  append_lists(which_);
  live_blocks_ = std::accumulate(block_count_.begin(), block_count_.end(), std::int64_t{0});
  // Lists of removed links are garbage in blocks_: compact when they are the majority.
  if (static_cast<std::int64_t>(blocks_.size()) > 2 * live_blocks_ + 4096) compact_lists();
  const auto added = static_cast<std::int64_t>(which_.size());
  if (path_ == MappingPath::PerNode) build_groups(false);  // uses which_ as scratch
  return added;
}

void ShellCoupling::compact_lists() {
  std::vector<I32>& next = query_;  // scratch
  next.clear();
  next.reserve(static_cast<std::size_t>(live_blocks_));
  for (std::size_t b = 0; b < block_offset_.size(); ++b) {
    const std::int64_t o = block_offset_[b];
    block_offset_[b] = static_cast<std::int64_t>(next.size());
    next.insert(next.end(), blocks_.begin() + o, blocks_.begin() + o + block_count_[b]);
  }
  blocks_.swap(next);
}

void ShellCoupling::partition_nodes() const {
  // Contiguous ranges of blocks (so that no vector block straddles two threads) with equal
  // numbers of (link, block) evaluations.
  const int threads = std::max(1, omp_get_max_threads());
  const auto nblocks = static_cast<std::size_t>(slots_) / lanes_;
  std::vector<std::int64_t> count(nblocks, 0);
  if (path_ == MappingPath::PerNode) {  // a group's block costs one evaluation per link
    for (std::size_t g = 0; g < group_count_.size(); ++g) {
      const I32* list = group_blocks_.data() + group_offset_[g];
      const std::int64_t links = group_first_[g + 1] - group_first_[g];
      for (I32 k = 0; k < group_count_[g]; ++k) count[static_cast<std::size_t>(list[k])] += links;
    }
  } else {
    for (std::size_t b = 0; b < block_offset_.size(); ++b) {
      const I32* list = blocks_.data() + block_offset_[b];
      for (I32 k = 0; k < block_count_[b]; ++k) ++count[static_cast<std::size_t>(list[k])];
    }
  }
  const std::int64_t total = std::accumulate(count.begin(), count.end(), std::int64_t{0});
  node_split_.assign(static_cast<std::size_t>(threads) + 1, static_cast<std::int64_t>(nblocks));
  node_split_[0] = 0;
  std::int64_t done = 0;
  int t = 1;
  for (std::size_t k = 0; k < nblocks && t < threads; ++k) {
    while (t < threads && done >= total * t / threads)
      node_split_[static_cast<std::size_t>(t++)] = static_cast<std::int64_t>(k);
    done += count[k];
  }
}

std::int64_t ShellCoupling::candidate_pairs() const {
  return std::accumulate(candidate_count_.begin(), candidate_count_.end(), std::int64_t{0});
}

std::int64_t ShellCoupling::candidate_blocks() const {
  return live_blocks_;
}

double ShellCoupling::link_weight_sum(Index link) const {
  LBMLSM_CHECK(link >= 0 && link < static_cast<Index>(weight_sum_.size()),
               "ShellCoupling::link_weight_sum: link " << link << " out of range");
  return weight_sum_[static_cast<std::size_t>(link)];
}

// ---- one coupling step -----------------------------------------------------------------------

CouplingStepReport ShellCoupling::prepare_step(const double* positions, const double* velocities) {
  LBMLSM_CHECK(initialized_, "ShellCoupling::prepare_step(): call initialize() first");
  LBMLSM_CHECK(velocities != nullptr, "ShellCoupling::prepare_step(): null velocities");
  CouplingStepReport report;
  prepared_ = false;
  double clock = omp_get_wtime();
  const auto lap = [&clock](double& into) {
    const double now = omp_get_wtime();
    into = now - clock;
    clock = now;
  };
  // Non-finite input is refused before anything changes: positions (with the coverage and the
  // Verlet criterion, one pass), then velocities.
  const double max_d2 = scan_positions(positions);
  load(positions, velocities);
  const bool rebuild = rebuild_every_step_ || max_d2 > 0.25 * skin_ * skin_;
  // The creation velocities below query the cell list: rebuild it first.
  if (rebuild) set_build_positions(positions);

  lap(report.seconds_input);

  // Reclassification (Sec. II C).
  touched_.clear();
  apply_coverage_changes();
  std::sort(touched_.begin(), touched_.end());
  touched_.erase(std::unique(touched_.begin(), touched_.end()), touched_.end());
  freed_.clear();
  bool changed = false;
  for (const Index node : touched_) {
    const NodeType type = lattice_.node_type(node);
    if (covered(node)) {
      if (type == NodeType::FLUID) {  // destruction (Nguyen & Ladd: simply removed)
        const MassMomentum removed = lattice_.convert_to_solid(node);
        report.destroyed_total.mass += removed.mass;
        report.destroyed_total.momentum += removed.momentum;
        ++report.destroyed;
        changed = true;
      } else if (type == NodeType::INACTIVE) {
        lattice_.set_node_type(node, NodeType::SOLID);
        ++report.solidified;
        changed = true;
      }
    } else if (type == NodeType::SOLID) {
      freed_.push_back(node);
    }
  }
  // Creation in layers: a freed node touching fluid becomes fluid; each layer's densities and
  // velocities are taken before any of its nodes is converted.
  while (!freed_.empty()) {
    layer_.clear();
    for (const Index node : freed_) {
      for (int i = 1; i < Q; ++i) {
        if (lattice_.node_type(grid_.neighbour(node, i)) == NodeType::FLUID) {
          layer_.push_back(node);
          break;
        }
      }
    }
    if (layer_.empty()) break;
    layer_density_.resize(layer_.size());
    layer_velocity_.resize(layer_.size());
    for (std::size_t k = 0; k < layer_.size(); ++k) {
      layer_density_[k] = lattice_.mean_neighbour_density(layer_[k]);
      const Eigen::Vector3d r = grid_.position(layer_[k]);
      bool found = false;
      layer_velocity_[k] = eq13_at(r.x(), r.y(), r.z(), &found);
      LBMLSM_CHECK(found, "ShellCoupling: the created fluid node at ("
                              << r.transpose() << ") has no interface LSM node within D = "
                              << cutoff_ << " for its wall velocity (Eq. 13): D is too small");
    }
    for (std::size_t k = 0; k < layer_.size(); ++k) {
      const MassMomentum added =
          lattice_.convert_to_fluid(layer_[k], layer_density_[k], layer_velocity_[k]);
      report.created_total.mass += added.mass;
      report.created_total.momentum += added.momentum;
      ++report.created;
    }
    changed = true;
    ++report.creation_layers;
    // Remove the layer from freed_ (both sorted).
    std::size_t w = 0, l = 0;
    for (const Index node : freed_) {
      while (l < layer_.size() && layer_[l] < node) ++l;
      if (l < layer_.size() && layer_[l] == node) continue;
      freed_[w++] = node;
    }
    freed_.resize(w);
  }
  for (const Index node : freed_) {  // freed, but no fluid next to it: vacuum
    lattice_.set_node_type(node, NodeType::INACTIVE);
    ++report.inactivated;
    changed = true;
  }

  lap(report.seconds_classify);
  if (changed) {
    lattice_.update_geometry();
    report.geometry_changed = true;
  }
  lap(report.seconds_geometry);
  if (rebuild) {
    rebuild_lists();
    report.neighbour_lists_rebuilt = true;
  } else if (changed) {
    report.new_links = update_lists_for_new_links();
  }
  lap(report.seconds_lists);

  link_pass(report);
  lap(report.seconds_wall_velocity);
  if (!unmapped_.empty()) {
    const BoundaryLink& link = lattice_.boundary_links()[static_cast<std::size_t>(unmapped_[0])];
    LBMLSM_CHECK(false, "ShellCoupling: " << unmapped_.size()
                                          << " boundary links have no interface LSM node within D = "
                                          << cutoff_ << " (e.g. the link at midpoint ("
                                          << link.midpoint.transpose()
                                          << ")): their wall velocity (Eq. 13) and force (Eq. 16) "
                                             "cannot be mapped; D is too small for the lattice");
  }
  prepared_ = true;
  return report;
}

}  // namespace lbmlsm::fluid
