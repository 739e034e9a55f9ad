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
// (√3/2)²: an LBM node at most this squared distance from an LSM node is SOLID (Sec. II C).
constexpr double kCover2 = 0.75;
// Largest |e_i / 2| of D3Q19: a link midpoint lies within this distance of its fluid node.
constexpr double kHalfDiagonal = 0.70710678118654757;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kNoBase = std::numeric_limits<int>::min();

std::int64_t link_key(const BoundaryLink& link) {
  return link.node * Q + link.direction;
}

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
  for (auto* v : {&px_, &py_, &pz_, &vx_, &vy_, &vz_, &bx_, &by_, &bz_}) v->assign(n, 0.0);
  cover_base_.assign(3 * n, kNoBase);
  cover_mask_.assign(n, 0);
  new_base_.assign(3 * n, kNoBase);
  new_mask_.assign(n, 0);
  cover_count_.assign(static_cast<std::size_t>(grid_.size()), 0);
  textra_start_.assign(n + 1, 0);
  thread_pool_.resize(static_cast<std::size_t>(std::max(1, omp_get_max_threads())));
}

void ShellCoupling::load(const double* positions, const double* velocities) {
  LBMLSM_CHECK(positions != nullptr, "ShellCoupling: null positions");
  const std::int64_t n = n_;
  std::int64_t bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    px_[u] = positions[3 * j];
    py_[u] = positions[3 * j + 1];
    pz_[u] = positions[3 * j + 2];
    if (!(std::isfinite(px_[u]) && std::isfinite(py_[u]) && std::isfinite(pz_[u]))) ++bad;
    if (velocities != nullptr) {
      vx_[u] = velocities[3 * j];
      vy_[u] = velocities[3 * j + 1];
      vz_[u] = velocities[3 * j + 2];
      if (!(std::isfinite(vx_[u]) && std::isfinite(vy_[u]) && std::isfinite(vz_[u]))) ++bad;
    } else {
      vx_[u] = vy_[u] = vz_[u] = 0.0;
    }
  }
  LBMLSM_CHECK(bad == 0, "ShellCoupling: " << bad
                                           << " interface nodes have non-finite positions or "
                                              "velocities");
}

// ---- coverage (√3/2 test) ----------------------------------------------------------------------

void ShellCoupling::update_coverage() {
  const std::int64_t n = n_;
  const Eigen::Vector3d o = grid_.origin();
  const int nx = grid_.nx(), ny = grid_.ny(), nz = grid_.nz();
  // The lattice nodes within √3/2 of a point p are among the 8 corners of the unit cell that
  // contains p: per axis, |x − p| ≤ √3/2 < 1 allows only floor(p) and floor(p) + 1.
#pragma omp parallel for schedule(static) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const double p[3] = {px_[u] - o.x(), py_[u] - o.y(), pz_[u] - o.z()};
    const int dims[3] = {nx, ny, nz};
    int base[3];
    bool outside = false;
    for (int a = 0; a < 3; ++a) {
      const double f = std::floor(p[a]);
      if (!(f >= -1.0 && f <= dims[a])) outside = true;  // no corner in the box
      base[a] = outside ? 0 : static_cast<int>(f);
    }
    std::uint8_t mask = 0;
    if (!outside) {
      for (int c = 0; c < 8; ++c) {
        const int x = base[0] + (c & 1), y = base[1] + ((c >> 1) & 1), z = base[2] + (c >> 2);
        if (x < 0 || x >= nx || y < 0 || y >= ny || z < 0 || z >= nz) continue;
        const double dx = p[0] - x, dy = p[1] - y, dz = p[2] - z;
        if (dx * dx + dy * dy + dz * dz <= kCover2) mask = static_cast<std::uint8_t>(mask | (1u << c));
      }
    }
    new_mask_[u] = mask;
    for (int a = 0; a < 3; ++a) new_base_[3 * u + a] = mask != 0 ? base[a] : kNoBase;
  }
  // Serial: apply the (few) changed masks to the counts; counts commute, so the result does not
  // depend on the order.
  const auto corner = [&](const int* base, int c) {
    return grid_.index(base[0] + (c & 1), base[1] + ((c >> 1) & 1), base[2] + (c >> 2));
  };
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const int* ob = &cover_base_[3 * u];
    const int* nb = &new_base_[3 * u];
    if (new_mask_[u] == cover_mask_[u] && (new_mask_[u] == 0 || (ob[0] == nb[0] &&
                                                                 ob[1] == nb[1] && ob[2] == nb[2])))
      continue;
    for (int c = 0; c < 8; ++c) {
      if (cover_mask_[u] & (1u << c)) {
        const Index node = corner(ob, c);
        auto& count = cover_count_[static_cast<std::size_t>(node)];
        LBMLSM_ASSERT(count > 0);
        if (--count == 0) touched_.push_back(node);
      }
    }
    for (int c = 0; c < 8; ++c) {
      if (new_mask_[u] & (1u << c)) {
        const Index node = corner(nb, c);
        auto& count = cover_count_[static_cast<std::size_t>(node)];
        LBMLSM_CHECK(count < std::numeric_limits<std::uint16_t>::max(),
                     "ShellCoupling: more than 65534 LSM nodes within sqrt(3)/2 of LBM node "
                         << node);
        if (count++ == 0) touched_.push_back(node);
      }
    }
    cover_mask_[u] = new_mask_[u];
    for (int a = 0; a < 3; ++a) cover_base_[3 * u + a] = nb[a];
  }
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
  std::sort(out.begin(), out.end());
}

Eigen::Vector3d ShellCoupling::eq13_at(double x, double y, double z, bool* found) const {
  // Candidates from the build positions within D + skin/2: every node within D now is among
  // them while no node moved more than skin/2 since the build (prepare_step() guarantees it).
  thread_local std::vector<I32> candidates;
  query_candidates(x, y, z, cutoff_ + 0.5 * skin_, candidates);
  double s = 0.0, vx = 0.0, vy = 0.0, vz = 0.0;
  for (const I32 jj : candidates) {
    const auto j = static_cast<std::size_t>(jj);
    const double dx = px_[j] - x, dy = py_[j] - y, dz = pz_[j] - z;
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 <= cutoff2_) {
      const double w = 1.0 / d2;  // Eq. (13)
      s += w;
      vx += w * vx_[j];
      vy += w * vy_[j];
      vz += w * vz_[j];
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
  load(positions, nullptr);
  std::fill(cover_count_.begin(), cover_count_.end(), std::uint16_t{0});
  std::fill(cover_mask_.begin(), cover_mask_.end(), std::uint8_t{0});
  std::fill(cover_base_.begin(), cover_base_.end(), kNoBase);
  touched_.clear();
  update_coverage();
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

  std::copy(px_.begin(), px_.end(), bx_.begin());
  std::copy(py_.begin(), py_.end(), by_.begin());
  std::copy(pz_.begin(), pz_.end(), bz_.begin());
  build_cell_list();
  rebuild_lists();
  initialized_ = true;
  CouplingStepReport unused;
  link_pass(unused);  // weight sums and unmapped links (velocities are zero)
  prepared_ = false;
}

// ---- Verlet lists ------------------------------------------------------------------------------

void ShellCoupling::rebuild_lists() {
  // Build positions and the cell list are current (the caller copied them).
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  link_slot_.resize(static_cast<std::size_t>(L));
  slot_key_.resize(static_cast<std::size_t>(L));
  smx_.resize(static_cast<std::size_t>(L));
  smy_.resize(static_cast<std::size_t>(L));
  smz_.resize(static_cast<std::size_t>(L));
  slot_offset_.resize(static_cast<std::size_t>(L));
  slot_count_.resize(static_cast<std::size_t>(L));
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    link_slot_[u] = static_cast<I32>(b);
    slot_key_[u] = link_key(links[u]);
    smx_[u] = links[u].midpoint.x();
    smy_[u] = links[u].midpoint.y();
    smz_[u] = links[u].midpoint.z();
  }
  // Links of one fluid node form a contiguous group; one cell-list query per group (radius
  // + √2/2 around the node), then a filter per link. Groups are split into contiguous blocks,
  // one per thread, and the blocks' lists concatenated in order: pool_ is the same for any
  // thread count.
  std::vector<std::int64_t> group_begin;
  for (std::int64_t b = 0; b < L; ++b) {
    if (b == 0 || links[static_cast<std::size_t>(b)].node !=
                      links[static_cast<std::size_t>(b - 1)].node)
      group_begin.push_back(b);
  }
  group_begin.push_back(L);
  const auto groups = static_cast<std::int64_t>(group_begin.size()) - 1;
  const double radius = cutoff_ + 0.5 * skin_;
  const double r2 = radius * radius;
  const int threads = L > kParallelLinks ? std::max(1, omp_get_max_threads()) : 1;
  if (static_cast<int>(thread_pool_.size()) < threads)
    thread_pool_.resize(static_cast<std::size_t>(threads));
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const std::int64_t g0 = groups * t / nt, g1 = groups * (t + 1) / nt;
    std::vector<I32>& pool = thread_pool_[static_cast<std::size_t>(t)];
    pool.clear();
    std::vector<I32> candidates;
    for (std::int64_t g = g0; g < g1; ++g) {
      const std::int64_t b0 = group_begin[static_cast<std::size_t>(g)];
      const std::int64_t b1 = group_begin[static_cast<std::size_t>(g + 1)];
      const Eigen::Vector3d r = grid_.position(links[static_cast<std::size_t>(b0)].node);
      query_candidates(r.x(), r.y(), r.z(), radius + kHalfDiagonal, candidates);
      for (std::int64_t b = b0; b < b1; ++b) {
        const auto u = static_cast<std::size_t>(b);
        slot_offset_[u] = static_cast<std::int64_t>(pool.size());
        for (const I32 jj : candidates) {
          const auto j = static_cast<std::size_t>(jj);
          const double dx = bx_[j] - smx_[u], dy = by_[j] - smy_[u], dz = bz_[j] - smz_[u];
          if (dx * dx + dy * dy + dz * dz <= r2) pool.push_back(jj);
        }
        slot_count_[u] = static_cast<I32>(static_cast<std::int64_t>(pool.size()) -
                                          slot_offset_[u]);
      }
    }
#pragma omp barrier
#pragma omp single
    {
      std::size_t total = 0;
      for (int k = 0; k < nt; ++k) total += thread_pool_[static_cast<std::size_t>(k)].size();
      pool_.resize(total);
    }
    std::size_t base = 0;
    for (int k = 0; k < t; ++k) base += thread_pool_[static_cast<std::size_t>(k)].size();
    std::copy(pool.begin(), pool.end(), pool_.begin() + static_cast<std::ptrdiff_t>(base));
    const std::int64_t b0 = group_begin[static_cast<std::size_t>(g0)];
    const std::int64_t b1 = group_begin[static_cast<std::size_t>(g1)];
    for (std::int64_t b = b0; b < b1; ++b)
      slot_offset_[static_cast<std::size_t>(b)] += static_cast<std::int64_t>(base);
  }
  base_slots_ = static_cast<I32>(L);

  // Transposed lists (LSM node → slots) by a counting sort; slots ascending per node.
  const auto n = static_cast<std::size_t>(n_);
  tbase_start_.assign(n + 1, 0);
  for (const I32 j : pool_) ++tbase_start_[static_cast<std::size_t>(j) + 1];
  for (std::size_t j = 0; j < n; ++j) tbase_start_[j + 1] += tbase_start_[j];
  tbase_.resize(pool_.size());
  {
    std::vector<std::int64_t> cursor(tbase_start_.begin(), tbase_start_.end() - 1);
    for (std::int64_t s = 0; s < L; ++s) {
      const auto u = static_cast<std::size_t>(s);
      const I32* list = pool_.data() + slot_offset_[u];
      for (I32 k = 0; k < slot_count_[u]; ++k)
        tbase_[static_cast<std::size_t>(cursor[static_cast<std::size_t>(list[k])]++)] =
            static_cast<I32>(s);
    }
  }
  textra_start_.assign(n + 1, 0);
  textra_.clear();
  ++list_rebuilds_;
}

bool ShellCoupling::update_lists_for_new_links(std::int64_t& new_links) {
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const std::vector<Index>& origins = lattice_.link_origins();
  std::swap(old_link_slot_, link_slot_);
  // Retire every old slot, then revive those whose link survived (a midpoint of +inf puts the
  // slot beyond D of every node, so the Eq. 16 gather skips it without a branch).
  for (const I32 s : old_link_slot_) smx_[static_cast<std::size_t>(s)] = kInf;
  const auto L = static_cast<std::int64_t>(links.size());
  link_slot_.resize(static_cast<std::size_t>(L));
  const double radius = cutoff_ + 0.5 * skin_;
  new_links = 0;
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    const BoundaryLink& link = links[u];
    const Index origin = origins[u];
    if (origin >= 0) {
      const I32 s = old_link_slot_[static_cast<std::size_t>(origin)];
      link_slot_[u] = s;
      smx_[static_cast<std::size_t>(s)] = link.midpoint.x();
      continue;
    }
    const auto s = static_cast<I32>(slot_key_.size());
    link_slot_[u] = s;
    slot_key_.push_back(link_key(link));
    smx_.push_back(link.midpoint.x());
    smy_.push_back(link.midpoint.y());
    smz_.push_back(link.midpoint.z());
    slot_offset_.push_back(static_cast<std::int64_t>(pool_.size()));
    query_candidates(link.midpoint.x(), link.midpoint.y(), link.midpoint.z(), radius, query_);
    pool_.insert(pool_.end(), query_.begin(), query_.end());
    slot_count_.push_back(static_cast<I32>(query_.size()));
    ++new_links;
  }
  const auto extra = static_cast<std::int64_t>(slot_key_.size()) - base_slots_;
  if (extra > std::max<std::int64_t>(256, base_slots_ / 4)) return false;
  if (new_links > 0 || extra > 0) build_extra_transpose();
  return true;
}

void ShellCoupling::build_extra_transpose() {
  // Live slots created since the rebuild, transposed, each node's entries sorted by link key.
  const auto n = static_cast<std::size_t>(n_);
  std::fill(textra_start_.begin(), textra_start_.end(), 0);
  const auto slots = static_cast<I32>(slot_key_.size());
  std::size_t total = 0;
  for (I32 s = base_slots_; s < slots; ++s) {
    const auto u = static_cast<std::size_t>(s);
    if (smx_[u] == kInf) continue;
    const I32* list = pool_.data() + slot_offset_[u];
    for (I32 k = 0; k < slot_count_[u]; ++k) ++textra_start_[static_cast<std::size_t>(list[k]) + 1];
    total += static_cast<std::size_t>(slot_count_[u]);
  }
  for (std::size_t j = 0; j < n; ++j) textra_start_[j + 1] += textra_start_[j];
  textra_.resize(total);
  cursor_.assign(textra_start_.begin(), textra_start_.end() - 1);
  std::vector<std::int64_t>& cursor = cursor_;
  for (I32 s = base_slots_; s < slots; ++s) {
    const auto u = static_cast<std::size_t>(s);
    if (smx_[u] == kInf) continue;
    const I32* list = pool_.data() + slot_offset_[u];
    for (I32 k = 0; k < slot_count_[u]; ++k)
      textra_[static_cast<std::size_t>(cursor[static_cast<std::size_t>(list[k])]++)] = s;
  }
  for (std::size_t j = 0; j < n; ++j) {
    std::sort(textra_.begin() + textra_start_[j], textra_.begin() + textra_start_[j + 1],
              [&](I32 a, I32 b) {
                return slot_key_[static_cast<std::size_t>(a)] <
                       slot_key_[static_cast<std::size_t>(b)];
              });
  }
}

std::int64_t ShellCoupling::candidate_pairs() const {
  std::int64_t total = 0;
  for (const I32 s : link_slot_) total += slot_count_[static_cast<std::size_t>(s)];
  return total;
}

double ShellCoupling::link_weight_sum(Index link) const {
  LBMLSM_CHECK(link >= 0 && link < static_cast<Index>(weight_sum_.size()),
               "ShellCoupling::link_weight_sum: link " << link << " out of range");
  return weight_sum_[static_cast<std::size_t>(link)];
}

// ---- Eq. (13) -----------------------------------------------------------------------------------

void ShellCoupling::link_pass(CouplingStepReport& report) {
  std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  weight_sum_.resize(static_cast<std::size_t>(L));
  const double d2max = cutoff2_;
#pragma omp parallel for schedule(static) if (L > kParallelLinks)
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    const auto s = static_cast<std::size_t>(link_slot_[u]);
    const double mx = smx_[s], my = smy_[s], mz = smz_[s];
    const I32* list = pool_.data() + slot_offset_[s];
    const I32 count = slot_count_[s];
    double sum = 0.0, vx = 0.0, vy = 0.0, vz = 0.0;
    for (I32 k = 0; k < count; ++k) {
      const auto j = static_cast<std::size_t>(list[k]);
      const double dx = px_[j] - mx, dy = py_[j] - my, dz = pz_[j] - mz;
      const double d2 = dx * dx + dy * dy + dz * dz;
      if (d2 <= d2max) {
        const double w = 1.0 / d2;  // Eq. (13): inverse-square weights
        sum += w;
        vx += w * vx_[j];
        vy += w * vy_[j];
        vz += w * vz_[j];
      }
    }
    weight_sum_[u] = sum;
    links[u].wall_velocity =
        sum > 0.0 ? Eigen::Vector3d(vx / sum, vy / sum, vz / sum) : Eigen::Vector3d::Zero();
  }
  // Serial, fixed order: the balance terms of the coming step and the unmapped links.
  unmapped_.clear();
  const double rho0 = lattice_.reference_density();
  double mass = 0.0;
  Eigen::Vector3d rest = Eigen::Vector3d::Zero();
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    if (!(weight_sum_[u] > 0.0)) unmapped_.push_back(b);
    const auto i = static_cast<std::size_t>(links[u].direction);
    const Eigen::Vector3d e(D3Q19::e[i][0], D3Q19::e[i][1], D3Q19::e[i][2]);
    const double a = D3Q19::a[i];
    mass -= 2.0 * rho0 * a * e.dot(links[u].wall_velocity) / D3Q19::cs2;  // Eq. (12)
    rest += 2.0 * rho0 * a * e;                                           // Eq. (15)
  }
  report.bounce_back_mass = mass;
  report.rest_momentum = rest;
  report.boundary_links = L;
  prepared_links_ = L;
}

// ---- one coupling step -----------------------------------------------------------------------

CouplingStepReport ShellCoupling::prepare_step(const double* positions, const double* velocities) {
  LBMLSM_CHECK(initialized_, "ShellCoupling::prepare_step(): call initialize() first");
  LBMLSM_CHECK(velocities != nullptr, "ShellCoupling::prepare_step(): null velocities");
  CouplingStepReport report;
  prepared_ = false;
  load(positions, velocities);

  // Verlet criterion: largest displacement since the build.
  const std::int64_t n = n_;
  double max_d2 = 0.0;
#pragma omp parallel for schedule(static) reduction(max : max_d2) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const double dx = px_[u] - bx_[u], dy = py_[u] - by_[u], dz = pz_[u] - bz_[u];
    max_d2 = std::max(max_d2, dx * dx + dy * dy + dz * dz);
  }
  const bool rebuild = rebuild_every_step_ || max_d2 > 0.25 * skin_ * skin_;
  if (rebuild) {
    // The creation velocities below query the cell list: rebuild it first.
    std::copy(px_.begin(), px_.end(), bx_.begin());
    std::copy(py_.begin(), py_.end(), by_.begin());
    std::copy(pz_.begin(), pz_.end(), bz_.begin());
    build_cell_list();
  }

  // Reclassification (Sec. II C).
  touched_.clear();
  update_coverage();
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

  if (changed) {
    lattice_.update_geometry();
    report.geometry_changed = true;
  }
  if (rebuild) {
    rebuild_lists();
    report.neighbour_lists_rebuilt = true;
  } else if (changed) {
    std::int64_t new_links = 0;
    if (update_lists_for_new_links(new_links)) {
      report.new_links = new_links;
    } else {
      std::copy(px_.begin(), px_.end(), bx_.begin());
      std::copy(py_.begin(), py_.end(), by_.begin());
      std::copy(pz_.begin(), pz_.end(), bz_.begin());
      build_cell_list();
      rebuild_lists();
      report.neighbour_lists_rebuilt = true;
      report.rebuilt_for_new_links = true;
    }
  }

  link_pass(report);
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

// ---- Eq. (16) -----------------------------------------------------------------------------------

void ShellCoupling::spread_forces(double* forces) const {
  LBMLSM_CHECK(prepared_, "ShellCoupling::spread_forces(): call prepare_step() first");
  LBMLSM_CHECK(lattice_.geometry_up_to_date() &&
                   static_cast<Index>(lattice_.boundary_links().size()) == prepared_links_,
               "ShellCoupling::spread_forces(): the lattice geometry changed since prepare_step()");
  LBMLSM_CHECK(forces != nullptr, "ShellCoupling::spread_forces(): null output");
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  const std::size_t slots = slot_key_.size();
  if (sgx_.size() < slots) {
    sgx_.resize(slots);
    sgy_.resize(slots);
    sgz_.resize(slots);
  }
  // Link-parallel: each link's force divided by its normalisation Σ 1/d².
#pragma omp parallel for schedule(static) if (L > kParallelLinks)
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    const auto s = static_cast<std::size_t>(link_slot_[u]);
    const double inv = 1.0 / weight_sum_[u];
    sgx_[s] = links[u].force.x() * inv;
    sgy_[s] = links[u].force.y() * inv;
    sgz_[s] = links[u].force.z() * inv;
  }
  // Node-parallel gather over the transposed lists, in ascending link (node, direction) order.
  const std::int64_t n = n_;
  const double d2max = cutoff2_;
  const double* mx = smx_.data();
  const double* my = smy_.data();
  const double* mz = smz_.data();
  const double* gx = sgx_.data();
  const double* gy = sgy_.data();
  const double* gz = sgz_.data();
  const std::int64_t* key = slot_key_.data();
#pragma omp parallel for schedule(dynamic, 512) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const double x = px_[u], y = py_[u], z = pz_[u];
    double fx = 0.0, fy = 0.0, fz = 0.0;
    const auto add = [&](I32 slot) {
      const auto s = static_cast<std::size_t>(slot);
      // Same expression as in link_pass() (x_j − r_b): the same d² bit for bit.
      const double dx = x - mx[s], dy = y - my[s], dz = z - mz[s];
      const double d2 = dx * dx + dy * dy + dz * dz;
      if (d2 <= d2max) {
        const double w = 1.0 / d2;  // Eq. (16)
        fx += w * gx[s];
        fy += w * gy[s];
        fz += w * gz[s];
      }
    };
    std::int64_t a = tbase_start_[u];
    const std::int64_t a1 = tbase_start_[u + 1];
    std::int64_t e = textra_start_[u];
    const std::int64_t e1 = textra_start_[u + 1];
    if (e == e1) {
      for (; a < a1; ++a) add(tbase_[static_cast<std::size_t>(a)]);
    } else {
      while (a < a1 || e < e1) {
        if (e == e1 || (a < a1 && key[tbase_[static_cast<std::size_t>(a)]] <
                                      key[textra_[static_cast<std::size_t>(e)]])) {
          add(tbase_[static_cast<std::size_t>(a++)]);
        } else {
          add(textra_[static_cast<std::size_t>(e++)]);
        }
      }
    }
    forces[3 * j] = fx;
    forces[3 * j + 1] = fy;
    forces[3 * j + 2] = fz;
  }
}

}  // namespace lbmlsm::fluid
