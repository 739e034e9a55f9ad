// The Eq. (13) and Eq. (16) passes of ShellCoupling over the Verlet lists (paper Sec. II C):
// the wall velocity of every link from the LSM nodes within D of its midpoint, and the spreading
// of the link forces back onto those nodes, for each MappingPath.
//
// Compiled with -ffp-contract=off (fluid_solver/CMakeLists.txt): the squared distances of
// Eqs. (13) and (16) must be bit-identical wherever they are computed, so that the two passes
// agree on which LSM nodes lie within D (an FMA in one place and not in the other could flip a
// borderline node and break Σ weights = 1).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/d3q19.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "mapping_vectors.hpp"

namespace lbmlsm::fluid {

namespace {

using namespace mapping;

// Below these sizes the loops run on one thread (OpenMP start-up would dominate).
constexpr std::int64_t kParallelLinks = 1024;
constexpr std::int64_t kParallelNodes = 4096;
constexpr int kAhead = 8;  // blocks prefetched ahead in the reference Eq. (13) and (16) loops

}  // namespace

void ShellCoupling::set_mapping(MappingPath path) {
  LBMLSM_CHECK(!initialized_, "ShellCoupling::set_mapping(): call before initialize()");
  path_ = path;
  lanes_ = path == MappingPath::Reference ? 4 : 8;
  arrange_nodes();
}

void ShellCoupling::arrange_nodes() {
  const auto n = static_cast<std::size_t>(n_);
  const double* ref = reference_.data();
  order_.resize(n);
  slot_.resize(n);
  std::iota(order_.begin(), order_.end(), I32{0});
  if (path_ == MappingPath::Reference) {
    // By rounded z, then rounded y, then x (ties by the caller's index): nearby nodes form runs
    // of consecutive indices along x; slot = internal index.
    std::stable_sort(order_.begin(), order_.end(), [ref](I32 a, I32 b) {
      const double az = std::round(ref[3 * a + 2]), bz = std::round(ref[3 * b + 2]);
      if (az != bz) return az < bz;
      const double ay = std::round(ref[3 * a + 1]), by = std::round(ref[3 * b + 1]);
      if (ay != by) return ay < by;
      return ref[3 * a] < ref[3 * b];
    });
    std::iota(slot_.begin(), slot_.end(), I32{0});
    slots_ = static_cast<Index>((n + 7) / 8 * 8);
  } else {
    // 2×2×2 bricks of the rounded reference positions (the LSM network is a cubic lattice of
    // spacing Δx in every scene), sorted by brick (z, y, x), then by corner: a ball of radius
    // D + skin/2 meets ≈ 26 % fewer such bricks than aligned runs of 8 along x (counted over
    // random centres on a full lattice, D = 5, skin = 1: 127 against 172), hence fewer vector
    // blocks per link. Two nodes on the same corner of one brick (another lattice spacing)
    // open a new block for that brick: slower, still correct.
    struct Key {
      double bz, by, bx;
      int corner;
    };
    // Rounded relative to the first node's offset from the integers, so that a lattice at
    // half-integer positions does not round its nodes on both sides of .5.
    const double shift[3] = {ref[0] - std::round(ref[0]), ref[1] - std::round(ref[1]),
                             ref[2] - std::round(ref[2])};
    std::vector<Key> key(n);
    for (std::size_t j = 0; j < n; ++j) {
      const double r[3] = {std::round(ref[3 * j] - shift[0]), std::round(ref[3 * j + 1] - shift[1]),
                           std::round(ref[3 * j + 2] - shift[2])};
      const double b[3] = {std::floor(0.5 * r[0]), std::floor(0.5 * r[1]), std::floor(0.5 * r[2])};
      const int corner = static_cast<int>(r[0] - 2.0 * b[0]) +
                         2 * static_cast<int>(r[1] - 2.0 * b[1]) +
                         4 * static_cast<int>(r[2] - 2.0 * b[2]);
      key[j] = Key{b[2], b[1], b[0], corner};
    }
    std::stable_sort(order_.begin(), order_.end(), [&key](I32 a, I32 b) {
      const Key& p = key[static_cast<std::size_t>(a)];
      const Key& q = key[static_cast<std::size_t>(b)];
      if (p.bz != q.bz) return p.bz < q.bz;
      if (p.by != q.by) return p.by < q.by;
      if (p.bx != q.bx) return p.bx < q.bx;
      return p.corner < q.corner;
    });
    I32 base = -8;
    int used = 0xff;  // corners taken in the current block
    for (std::size_t u = 0; u < n; ++u) {
      const Key& k = key[static_cast<std::size_t>(order_[u])];
      const bool same_brick = u > 0 && [&] {
        const Key& p = key[static_cast<std::size_t>(order_[u - 1])];
        return p.bz == k.bz && p.by == k.by && p.bx == k.bx;
      }();
      if (!same_brick || (used & (1 << k.corner)) != 0) {
        base += 8;
        used = 0;
      }
      used |= 1 << k.corner;
      slot_[u] = base + k.corner;
    }
    slots_ = static_cast<Index>(base) + 8;
  }
  // Where each node's x sits in the blocked arrays (y, z: + lanes, + 2 lanes), precomputed:
  // lanes_ is not a compile-time constant, and its division cost more than the copy in load().
  LBMLSM_CHECK(3 * slots_ < std::numeric_limits<std::int32_t>::max(),
               "ShellCoupling: " << slots_ << " vector slots exceed the 32-bit index");
  blocked_.resize(n);
  for (std::size_t u = 0; u < n; ++u) {
    const auto slot = static_cast<std::size_t>(slot_[u]);
    blocked_[u] = static_cast<std::uint32_t>(3 * lanes_ * (slot / lanes_) + slot % lanes_);
  }
  // Blocked arrays by slot (padding slots at +inf, at rest).
  pos4_.assign(3 * static_cast<std::size_t>(slots_), std::numeric_limits<double>::infinity());
  vel4_.assign(3 * static_cast<std::size_t>(slots_), 0.0);
  force4_.assign(3 * static_cast<std::size_t>(slots_), 0.0);
}

// ---- Eq. (13) -----------------------------------------------------------------------------------

void ShellCoupling::link_pass(CouplingStepReport& report) {
  std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  weight_sum_.resize(static_cast<std::size_t>(L));
  switch (path_) {
    case MappingPath::Reference:
      wall_velocities_reference();
      break;
    case MappingPath::Fast:
      wall_velocities_fast();
      break;
    case MappingPath::PerNode:
      wall_velocities_per_node();
      break;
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

void ShellCoupling::wall_velocities_reference() {
  // Link-parallel. Lane l of the vector sums takes the LSM nodes with internal index ≡ l (mod 4)
  // in ascending order (aligned blocks of 4, masked to d ≤ D).
  std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  const double* pos = pos4_.data();
  const double* vel = vel4_.data();
  const V4 d2max = splat(cutoff2_);
#pragma omp parallel for schedule(static) if (L > kParallelLinks)
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    const Eigen::Vector3d& m = links[u].midpoint;
    const V4 mx = splat(m.x()), my = splat(m.y()), mz = splat(m.z());
    const I32* list = blocks_.data() + block_offset_[u];
    const I32 count = block_count_[u];
    V4 sum = splat(0.0), sx = splat(0.0), sy = splat(0.0), sz = splat(0.0);
    for (I32 k = 0; k < count; ++k) {
      const std::size_t j = 12 * static_cast<std::size_t>(list[k]);
      if (k + kAhead < count) {
        const std::size_t a = 12 * static_cast<std::size_t>(list[k + kAhead]);
        __builtin_prefetch(pos + a, 0, 3);
        __builtin_prefetch(pos + a + 11, 0, 3);
        __builtin_prefetch(vel + a, 0, 3);
        __builtin_prefetch(vel + a + 11, 0, 3);
      }
      const V4 dx = load4(pos + j) - mx;
      const V4 dy = load4(pos + j + 4) - my;
      const V4 dz = load4(pos + j + 8) - mz;
      const V4 d2 = dx * dx + dy * dy + dz * dz;
      const V4 w = select(d2 <= d2max, 1.0 / d2);  // Eq. (13): 1/d² within D, else +0
      sum += w;
      sx += w * load4(vel + j);
      sy += w * load4(vel + j + 4);
      sz += w * load4(vel + j + 8);
    }
    const double total = reduce(sum);
    weight_sum_[u] = total;
    links[u].wall_velocity =
        total > 0.0 ? Eigen::Vector3d(reduce(sx) / total, reduce(sy) / total, reduce(sz) / total)
                    : Eigen::Vector3d::Zero();
  }
}

void ShellCoupling::wall_velocities_fast() {
  // As the reference with blocks of 8 (bricks, see arrange_nodes()): lane l takes the LSM nodes
  // in slot ≡ l (mod 8) in ascending order, the lanes combined in a fixed order. No software
  // prefetch: a link's blocks are mostly consecutive bricks, and dropping the reference's
  // prefetches made this loop 7-9 % faster (alternating runs, bench_mapping --radius 30).
  std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  const double* pos = pos4_.data();
  const double* vel = vel4_.data();
  const V8 d2max = splat8(cutoff2_);
#pragma omp parallel for schedule(static) if (L > kParallelLinks)
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    const Eigen::Vector3d& m = links[u].midpoint;
    const V8 mx = splat8(m.x()), my = splat8(m.y()), mz = splat8(m.z());
    const I32* list = blocks_.data() + block_offset_[u];
    const I32 count = block_count_[u];
    V8 sum = splat8(0.0), sx = splat8(0.0), sy = splat8(0.0), sz = splat8(0.0);
    for (I32 k = 0; k < count; ++k) {
      const std::size_t j = 24 * static_cast<std::size_t>(list[k]);
      const V8 w = weights8(pos + j, mx, my, mz, d2max);  // Eq. (13)
      sum += w;
      sx = fma8(w, load8(vel + j), sx);
      sy = fma8(w, load8(vel + j + 8), sy);
      sz = fma8(w, load8(vel + j + 16), sz);
    }
    const double total = reduce(sum);
    weight_sum_[u] = total;
    links[u].wall_velocity =
        total > 0.0 ? Eigen::Vector3d(reduce(sx) / total, reduce(sy) / total, reduce(sz) / total)
                    : Eigen::Vector3d::Zero();
  }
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
  gx_.resize(static_cast<std::size_t>(L));
  gy_.resize(static_cast<std::size_t>(L));
  gz_.resize(static_cast<std::size_t>(L));
  // Each link's force divided by its normalisation Σ 1/d² (Eq. 16).
#pragma omp parallel for schedule(static) if (L > kParallelLinks)
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    const double inv = 1.0 / weight_sum_[u];
    gx_[u] = links[u].force.x() * inv;
    gy_[u] = links[u].force.y() * inv;
    gz_[u] = links[u].force.z() * inv;
  }
  // The ranges follow the current OpenMP thread count (recomputed if it changed since the
  // build; the result does not depend on it).
  if (static_cast<int>(node_split_.size()) - 1 != std::max(1, omp_get_max_threads()))
    partition_nodes();
  switch (path_) {
    case MappingPath::Reference:
      scatter_reference();
      break;
    case MappingPath::Fast:
      scatter_fast();
      break;
    case MappingPath::PerNode:
      scatter_per_node();
      break;
  }
  // Back to the caller's order.
  const double* f4 = force4_.data();
  const std::size_t lanes = lanes_;
  const std::int64_t n = n_;
#pragma omp parallel for schedule(static) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const std::int64_t c = order_[u];
    const std::size_t q = blocked_[u];
    forces[3 * c] = f4[q];
    forces[3 * c + 1] = f4[q + lanes];
    forces[3 * c + 2] = f4[q + 2 * lanes];
  }
}

void ShellCoupling::thread_blocks_range(int t, bool parallel, I32& lo, I32& hi) const {
  lo = static_cast<I32>(parallel ? node_split_[static_cast<std::size_t>(t)] : 0);
  hi = static_cast<I32>(parallel ? node_split_[static_cast<std::size_t>(t) + 1]
                                 : slots_ / static_cast<Index>(lanes_));
}

void ShellCoupling::scatter_reference() const {
  // Scatter in ascending link order; thread t adds only to its range of blocks
  // [split_t, split_t+1), so every node receives its terms in ascending link order whatever the
  // thread count. Terms beyond D are +0 (no change).
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  const double* pos = pos4_.data();
  double* f4 = force4_.data();
  const V4 d2max = splat(cutoff2_);
  const int threads = static_cast<int>(node_split_.size()) - 1;
  const bool parallel = threads > 1 && n_ > kParallelNodes && L > kParallelLinks;
#pragma omp parallel num_threads(parallel ? threads : 1)
  {
    I32 lo = 0, hi = 0;
    thread_blocks_range(omp_get_thread_num(), parallel, lo, hi);
    std::fill(f4 + 12 * static_cast<std::size_t>(lo), f4 + 12 * static_cast<std::size_t>(hi), 0.0);
    for (std::int64_t b = 0; b < L; ++b) {
      const auto u = static_cast<std::size_t>(b);
      const BlockSpan span =
          blocks_within(blocks_.data() + block_offset_[u], block_count_[u], lo, hi);
      if (span.empty()) continue;
      const Eigen::Vector3d& m = links[u].midpoint;
      const V4 mx = splat(m.x()), my = splat(m.y()), mz = splat(m.z());
      const V4 g0 = splat(gx_[u]), g1 = splat(gy_[u]), g2 = splat(gz_[u]);
      for (const I32* k = span.begin; k < span.end; ++k) {
        const std::size_t j = 12 * static_cast<std::size_t>(*k);
        if (k + kAhead < span.end) {
          const std::size_t a = 12 * static_cast<std::size_t>(k[kAhead]);
          __builtin_prefetch(pos + a, 0, 3);
          __builtin_prefetch(pos + a + 11, 0, 3);
          __builtin_prefetch(f4 + a, 1, 3);
          __builtin_prefetch(f4 + a + 11, 1, 3);
        }
        // Same expression as in wall_velocities_reference() (x_j − r_b): the same d² bit for bit.
        const V4 dx = load4(pos + j) - mx;
        const V4 dy = load4(pos + j + 4) - my;
        const V4 dz = load4(pos + j + 8) - mz;
        const V4 d2 = dx * dx + dy * dy + dz * dz;
        const V4 w = select(d2 <= d2max, 1.0 / d2);  // Eq. (16)
        double* f = f4 + j;
        store4(f, load4(f) + w * g0);
        store4(f + 4, load4(f + 4) + w * g1);
        store4(f + 8, load4(f + 8) + w * g2);
      }
    }
  }
}

void ShellCoupling::scatter_fast() const {
  // As the reference with blocks of 8 and the weights of weights8() (those of Eq. 13); no
  // software prefetch (see wall_velocities_fast()).
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  const double* pos = pos4_.data();
  double* f4 = force4_.data();
  const V8 d2max = splat8(cutoff2_);
  const int threads = static_cast<int>(node_split_.size()) - 1;
  const bool parallel = threads > 1 && n_ > kParallelNodes && L > kParallelLinks;
#pragma omp parallel num_threads(parallel ? threads : 1)
  {
    I32 lo = 0, hi = 0;
    thread_blocks_range(omp_get_thread_num(), parallel, lo, hi);
    std::fill(f4 + 24 * static_cast<std::size_t>(lo), f4 + 24 * static_cast<std::size_t>(hi), 0.0);
    for (std::int64_t b = 0; b < L; ++b) {
      const auto u = static_cast<std::size_t>(b);
      const BlockSpan span =
          blocks_within(blocks_.data() + block_offset_[u], block_count_[u], lo, hi);
      if (span.empty()) continue;
      const Eigen::Vector3d& m = links[u].midpoint;
      const V8 mx = splat8(m.x()), my = splat8(m.y()), mz = splat8(m.z());
      const V8 g0 = splat8(gx_[u]), g1 = splat8(gy_[u]), g2 = splat8(gz_[u]);
      for (const I32* k = span.begin; k < span.end; ++k) {
        const std::size_t j = 24 * static_cast<std::size_t>(*k);
        const V8 w = weights8(pos + j, mx, my, mz, d2max);  // Eq. (16)
        double* f = f4 + j;
        store8(f, fma8(w, g0, load8(f)));
        store8(f + 8, fma8(w, g1, load8(f + 8)));
        store8(f + 16, fma8(w, g2, load8(f + 16)));
      }
    }
  }
}

}  // namespace lbmlsm::fluid
