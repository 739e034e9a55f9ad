#include "lbmlsm/solid/spring_network.hpp"

#include <omp.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <utility>

#include "deterministic_sum.hpp"
#include "lbmlsm/common/check.hpp"

#include "spring_network_detail.hpp"

namespace lbmlsm::solid {

using namespace detail;

namespace {

// SplitMix64: a tiny, well-mixed, platform-independent hash for the deterministic start vector.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
double unit_interval_hash(std::uint64_t key) {  // uniform in [-1, 1)
  return static_cast<double>(splitmix64(key) >> 11) * 0x1.0p-52 - 1.0;
}

double dot(const NodeArrays& a, const NodeArrays& b) {
  return detail::deterministic_sum(
      a.size(), [&](std::size_t i) { return a.x[i] * b.x[i] + a.y[i] * b.y[i] + a.z[i] * b.z[i]; });
}

// Lookup of a lattice site's node index: a dense grid over the bounding box when that is not
// much larger than the node count (the shell fills ~1/6 of its box), else sorted keys.
class SiteIndex {
 public:
  explicit SiteIndex(const std::vector<Eigen::Vector3i>& sites) {
    lo_ = sites.front();
    hi_ = sites.front();
    for (const auto& s : sites) {
      lo_ = lo_.cwiseMin(s);
      hi_ = hi_.cwiseMax(s);
    }
    const Eigen::Vector3i extent = hi_ - lo_ + Eigen::Vector3i::Ones();
    ext_ = extent.cast<std::int64_t>();
    const double cells = static_cast<double>(ext_.x()) * ext_.y() * ext_.z();
    dense_ = cells <= 32.0 * static_cast<double>(sites.size()) + 4.0e6;
    if (dense_) {
      grid_.assign(static_cast<std::size_t>(cells), -1);
      for (std::size_t n = 0; n < sites.size(); ++n) {
        std::int32_t& slot = grid_[static_cast<std::size_t>(cell(sites[n]))];
        LBMLSM_CHECK(slot < 0, "spring network: duplicate lattice site ("
                                   << sites[n].x() << ", " << sites[n].y() << ", " << sites[n].z()
                                   << ") at positions " << slot << " and " << n
                                   << " of the site list");
        slot = static_cast<std::int32_t>(n);
      }
    } else {
      sorted_.reserve(sites.size());
      for (std::size_t n = 0; n < sites.size(); ++n) {
        sorted_.emplace_back(cell(sites[n]), static_cast<std::int32_t>(n));
      }
      std::sort(sorted_.begin(), sorted_.end());
      for (std::size_t n = 1; n < sorted_.size(); ++n) {
        LBMLSM_CHECK(sorted_[n].first != sorted_[n - 1].first,
                     "spring network: duplicate lattice site at positions "
                         << sorted_[n - 1].second << " and " << sorted_[n].second
                         << " of the site list");
      }
    }
  }

  /// Node index of site s, or -1 if s is not in the network.
  std::int32_t find(const Eigen::Vector3i& s) const {
    if ((s.array() < lo_.array()).any() || (s.array() > hi_.array()).any()) return -1;
    const std::int64_t key = cell(s);
    if (dense_) return grid_[static_cast<std::size_t>(key)];
    const auto it = std::lower_bound(sorted_.begin(), sorted_.end(),
                                     std::make_pair(key, std::numeric_limits<std::int32_t>::min()));
    return (it != sorted_.end() && it->first == key) ? it->second : -1;
  }

 private:
  std::int64_t cell(const Eigen::Vector3i& s) const {
    const Eigen::Matrix<std::int64_t, 3, 1> d = (s - lo_).cast<std::int64_t>();
    return (d.x() * ext_.y() + d.y()) * ext_.z() + d.z();
  }

  Eigen::Vector3i lo_, hi_;
  Eigen::Matrix<std::int64_t, 3, 1> ext_;
  bool dense_ = true;
  std::vector<std::int32_t> grid_;
  std::vector<std::pair<std::int64_t, std::int32_t>> sorted_;
};

}  // namespace

const std::array<Eigen::Vector3i, SpringNetwork::kSlots>& SpringNetwork::slot_offsets() {
  return kSlotOffsets;
}

SpringNetwork::SpringNetwork(const std::vector<Eigen::Vector3i>& sites,
                             const Eigen::Vector3d& origin, double young_modulus, double density)
    : node_count_(sites.size()),
      young_modulus_(young_modulus),
      density_(density),
      // Sec. II B: E = 5k/(2Δx) and ρ_s = M/Δx³ with Δx = 1.
      spring_constant_(0.4 * young_modulus),
      node_mass_(density),
      origin_(origin),
      sites_(sites) {
  // The upper limit keeps the absent-bond padding of the force kernel finite (k·r0/√tiny).
  LBMLSM_CHECK(std::isfinite(young_modulus) && young_modulus > 0.0 && young_modulus < 1e100,
               "spring network: Young's modulus E = "
                   << young_modulus << " must be positive, finite and below 1e100");
  LBMLSM_CHECK(std::isfinite(density) && density > 0.0,
               "spring network: density rho_s = " << density << " must be positive and finite");
  LBMLSM_CHECK(origin.allFinite(),
               "spring network: origin (" << origin.transpose() << ") must be finite");
  LBMLSM_CHECK(!sites.empty(), "spring network: no lattice sites");
  LBMLSM_CHECK(sites.size() < static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()),
               "spring network: " << sites.size() << " sites exceed the int32 node index");

  reference_.resize(node_count_);
  for (std::size_t n = 0; n < node_count_; ++n) {
    reference_.x[n] = origin.x() + sites[n].x();
    reference_.y[n] = origin.y() + sites[n].y();
    reference_.z[n] = origin.z() + sites[n].z();
  }

  // Neighbour table, built once: the force kernel then only streams int32 indices.
  const SiteIndex index(sites);
  neighbours_.resize(static_cast<std::size_t>(kSlots) * node_count_);
  std::size_t bonds = 0;
  for (std::size_t n = 0; n < node_count_; ++n) {
    for (int s = 0; s < kSlots; ++s) {
      const std::int32_t j = index.find(sites[n] + kSlotOffsets[s]);
      neighbours_[s * node_count_ + n] = j >= 0 ? j : static_cast<std::int32_t>(n);
      if (j >= 0 && s % 2 == 0) ++bonds;  // even slots: each bond once
    }
  }
  bond_count_ = bonds;

  // Plane-sweep structure: planes are maximal index ranges of equal site x; it applies if the
  // node order is sorted by x (then a bond of an up slot always reaches the next plane).
  sweepable_ = true;
  for (std::size_t i = 1; i < node_count_ && sweepable_; ++i) {
    sweepable_ = sites[i].x() >= sites[i - 1].x();
  }
  if (!sweepable_) return;
  plane_begin_.push_back(0);
  for (std::size_t i = 1; i < node_count_; ++i) {
    if (sites[i].x() != sites[i - 1].x()) plane_begin_.push_back(i);
  }
  plane_begin_.push_back(node_count_);
  even_bond_mask_.assign(node_count_, 0);
  for (std::size_t i = 0; i < node_count_; ++i) {
    for (int s = 0; s < kSlots; s += 2) {
      if (neighbour(i, s) != static_cast<std::int32_t>(i))
        even_bond_mask_[i] = static_cast<std::uint16_t>(even_bond_mask_[i] | (1u << (s / 2)));
    }
  }
  const std::size_t planes = plane_begin_.size() - 1;
  for (std::size_t q = 0; q < planes; ++q) {
    max_plane_nodes_ = std::max(max_plane_nodes_, plane_begin_[q + 1] - plane_begin_[q]);
    // Runs of one slot in node order: bond (i, j) extends the last run if i and j both follow it.
    auto add_runs = [&](int slot) {
      const std::size_t group = runs_.size();
      for (std::size_t i = plane_begin_[q]; i < plane_begin_[q + 1]; ++i) {
        const std::int32_t j = neighbour(i, slot);
        if (j == static_cast<std::int32_t>(i)) continue;
        const auto ii = static_cast<std::int32_t>(i);
        if (runs_.size() > group) {
          BondRun& last = runs_.back();
          if (last.i + last.length == ii && last.j + last.length == j && last.length < kMaxRun) {
            ++last.length;
            continue;
          }
        }
        runs_.push_back(BondRun{ii, j, 1, slot});
      }
    };
    run_begin_.push_back(runs_.size());
    for (const int slot : kInPlaneSlots) add_runs(slot);
    run_begin_.push_back(runs_.size());
    for (const int slot : kUpSlots) add_runs(slot);
  }
  run_begin_.push_back(runs_.size());
  // The sweep relies on: in-plane runs stay in plane q, up runs land in plane q + 1.
  for (std::size_t q = 0; q < planes; ++q) {
    for (std::size_t r = run_begin_[2 * q]; r < run_begin_[2 * q + 2]; ++r) {
      const BondRun& b = runs_[r];
      const std::size_t target = r < run_begin_[2 * q + 1] ? q : q + 1;
      LBMLSM_CHECK(target < planes && static_cast<std::size_t>(b.j) >= plane_begin_[target] &&
                       static_cast<std::size_t>(b.j + b.length) <= plane_begin_[target + 1],
                   "spring network: bond run of slot " << b.slot << " from node " << b.i
                                                       << " leaves plane " << target);
    }
  }
}

void SpringNetwork::set_stiffness_scales(const std::vector<double>& scales) {
  LBMLSM_CHECK(scales.size() == node_count_, "spring network: " << scales.size()
                                                                << " stiffness scales for "
                                                                << node_count_ << " nodes");
  half_constants_.resize(node_count_);
  for (std::size_t i = 0; i < node_count_; ++i) {
    LBMLSM_CHECK(std::isfinite(scales[i]) && scales[i] > 0.0 && scales[i] < 1e6,
                 "spring network: stiffness scale " << scales[i] << " of node " << i
                                                    << " must be positive, finite and below 1e6");
    half_constants_[i] = 0.5 * spring_constant_ * scales[i];
  }
  scales_ = scales;
}

int SpringNetwork::coordination(std::size_t node) const {
  int c = 0;
  for (int s = 0; s < kSlots; ++s) c += neighbour(node, s) != static_cast<std::int32_t>(node);
  return c;
}

void SpringNetwork::reference_spring_forces(const NodeArrays& positions, NodeArrays& forces) const {
  LBMLSM_CHECK(positions.size() == node_count_, "spring forces: positions hold "
                                                    << positions.size() << " nodes, network has "
                                                    << node_count_);
  forces.resize(node_count_);  // no-op (no allocation) once sized
  const double* px = positions.x.data();
  const double* py = positions.y.data();
  const double* pz = positions.z.data();
  double* fx = forces.x.data();
  double* fy = forces.y.data();
  double* fz = forces.z.data();
  const double k = spring_constant_;
  const double* kh = half_constants_.empty() ? nullptr : half_constants_.data();
  const std::size_t n = node_count_;
  const bool parallel = n >= SpringNetwork::kMinParallelNodes;
  const Index blocks = static_cast<Index>((n + kForceBlock - 1) / kForceBlock);

  // Per-node gather: node i sums its own 18 bond forces in slot order, so no two threads write
  // the same entry (no atomics) and each node's arithmetic is the same for any thread count;
  // the blocks are fixed (absolute) index ranges, so even the SIMD-lane/remainder split of a node
  // does not depend on the thread count. Each spring is evaluated from both ends; the two
  // evaluations see exactly negated bond vectors and hence give exactly opposite forces.
  // Layout: the inner loop runs over the nodes of a block for one slot (slot-major neighbour
  // table, contiguous indices and own positions, gathered neighbour positions) so that it
  // vectorises; the block's force sums stay in a small stack buffer (L1).
#pragma omp parallel for schedule(static) if (parallel)
  for (Index b = 0; b < blocks; ++b) {
    const std::size_t i0 = static_cast<std::size_t>(b) * kForceBlock;
    const std::size_t len = std::min(kForceBlock, n - i0);
    double sx[kForceBlock], sy[kForceBlock], sz[kForceBlock];
    for (std::size_t l = 0; l < len; ++l) sx[l] = sy[l] = sz[l] = 0.0;
    for (int s = 0; s < kSlots; ++s) {
      const std::int32_t* nb = neighbours_.data() + s * n + i0;
      const double r0 = kRestLength[s];
#pragma omp simd
      for (std::size_t l = 0; l < len; ++l) {
        const std::int32_t j = nb[l];
        const double dx = px[j] - px[i0 + l];
        const double dy = py[j] - py[i0 + l];
        const double dz = pz[j] - pz[i0 + l];
        const double r2 = dx * dx + dy * dy + dz * dz + kTinySquaredLength;
        // Eq. (9): k (|r| − r0)/|r| times the bond vector, pulling i towards j when stretched
        // (k_ij = k s_i/2 + k s_j/2 with stiffness scales, the same bits from both ends).
        const double kb = kh != nullptr ? kh[i0 + l] + kh[j] : k;
        const double c = kb * (1.0 - r0 / std::sqrt(r2));
        sx[l] += c * dx;
        sy[l] += c * dy;
        sz[l] += c * dz;
      }
    }
    for (std::size_t l = 0; l < len; ++l) {
      fx[i0 + l] = sx[l];
      fy[i0 + l] = sy[l];
      fz[i0 + l] = sz[l];
    }
  }
}

double SpringNetwork::elastic_energy(const NodeArrays& positions) const {
  LBMLSM_CHECK(positions.size() == node_count_, "elastic energy: positions hold "
                                                    << positions.size() << " nodes, network has "
                                                    << node_count_);
  node_energy_.resize(node_count_);  // no-op (no allocation) once sized
  fill_node_energies(positions, node_energy_.data());
  return sum_node_energies(node_energy_);
}

double SpringNetwork::sum_node_energies(const std::vector<double>& node_energy) const {
  LBMLSM_CHECK(node_energy.size() == node_count_,
               "elastic energy: " << node_energy.size() << " node energies, network has "
                                  << node_count_);
  const double* e = node_energy.data();
  // Blocked sum for thread-count independence (deterministic_sum.hpp).
  return detail::deterministic_sum(node_count_, [e](std::size_t i) { return e[i]; });
}

void SpringNetwork::fill_node_energies(const NodeArrays& positions, double* __restrict e) const {
  const double half_k = 0.5 * spring_constant_;
  const double* kh = half_constants_.empty() ? nullptr : half_constants_.data();
  // Eq. (8), each spring once (even slots): node i's energy is the sum over its even slots, in
  // slot order, of ½k_ij(|r_ij| − |r_ij⁰|)².
  if (!sweepable_) {
    const auto n = static_cast<Index>(node_count_);
#pragma omp parallel for schedule(static) if (node_count_ >= SpringNetwork::kMinParallelNodes)
    for (Index ii = 0; ii < n; ++ii) {
      const auto i = static_cast<std::size_t>(ii);
      double sum = 0.0;
      for (int s = 0; s < kSlots; s += 2) {
        const std::int32_t j = neighbour(i, s);
        if (j == static_cast<std::int32_t>(i)) continue;
        const double dx = positions.x[j] - positions.x[i];
        const double dy = positions.y[j] - positions.y[i];
        const double dz = positions.z[j] - positions.z[i];
        const double stretch = std::sqrt(dx * dx + dy * dy + dz * dz) - kRestLength[s];
        sum += (kh == nullptr ? half_k : 0.5 * bond_constant(i, s)) * stretch * stretch;
      }
      e[i] = sum;
    }
    return;
  }
  // The same sums from the bond runs (contiguous vector loads at both ends; the gathers of the
  // neighbour table are several times slower on this machine): each node's terms are added in
  // slot order into e[i].
  const double* __restrict px = positions.x.data();
  const double* __restrict py = positions.y.data();
  const double* __restrict pz = positions.z.data();
  const auto planes = static_cast<Index>(plane_begin_.size() - 1);
  const bool parallel = node_count_ >= SpringNetwork::kMinParallelNodes;
#pragma omp parallel for schedule(static) if (parallel)
  for (Index q = 0; q < planes; ++q) {
    const std::size_t r_begin = run_begin_[2 * static_cast<std::size_t>(q)];
    const std::size_t r_end = run_begin_[2 * static_cast<std::size_t>(q) + 2];
    std::fill(e + plane_begin_[static_cast<std::size_t>(q)],
              e + plane_begin_[static_cast<std::size_t>(q) + 1], 0.0);
    for (int s = 0; s < kSlots; s += 2) {  // slot order; a plane's runs of one slot are adjacent
      const double r0 = kRestLength[s];
      for (std::size_t r = r_begin; r < r_end; ++r) {
        const BondRun& b = runs_[r];
        if (b.slot != s) continue;
        const std::size_t i0 = static_cast<std::size_t>(b.i), j0 = static_cast<std::size_t>(b.j);
        const auto len = static_cast<std::size_t>(b.length);
#pragma omp simd
        for (std::size_t l = 0; l < len; ++l) {
          const double dx = px[j0 + l] - px[i0 + l];
          const double dy = py[j0 + l] - py[i0 + l];
          const double dz = pz[j0 + l] - pz[i0 + l];
          const double stretch = std::sqrt(dx * dx + dy * dy + dz * dz) - r0;
          const double half = kh != nullptr ? 0.5 * (kh[i0 + l] + kh[j0 + l]) : half_k;
          e[i0 + l] += half * stretch * stretch;
        }
      }
    }
  }
}

std::vector<std::size_t> SpringNetwork::plane_ranges(const std::vector<std::int64_t>& ids) const {
  for (std::size_t k = 0; k < ids.size(); ++k) {
    LBMLSM_CHECK(ids[k] >= 0 && static_cast<std::size_t>(ids[k]) < node_count_ &&
                     (k == 0 || ids[k] > ids[k - 1]),
                 "spring network: gathered node " << ids[k] << " (entry " << k
                                                  << ") is not an increasing node index below "
                                                  << node_count_);
  }
  const std::size_t planes = plane_count();
  std::vector<std::size_t> first(planes + 1);
  for (std::size_t q = 0; q <= planes; ++q) {
    const auto begin = static_cast<std::int64_t>(plane_begin(q));
    first[q] = static_cast<std::size_t>(std::lower_bound(ids.begin(), ids.end(), begin) - ids.begin());
  }
  return first;
}

Eigen::Matrix3d SpringNetwork::node_stress(const NodeArrays& positions, std::size_t node) const {
  LBMLSM_CHECK(positions.size() == node_count_ && node < node_count_,
               "node stress: node " << node << " of " << positions.size()
                                    << " positions, network has " << node_count_);
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  const Eigen::Vector3d xi(positions.x[node], positions.y[node], positions.z[node]);
  for (int s = 0; s < kSlots; ++s) {
    const std::int32_t j = neighbour(node, s);
    if (j == static_cast<std::int32_t>(node)) continue;
    const Eigen::Vector3d d = Eigen::Vector3d(positions.x[j], positions.y[j], positions.z[j]) - xi;
    const double r = d.norm();
    // Tension k(|r| − r0) along the bond; half of each bond's virial belongs to each end.
    sigma += 0.5 * bond_constant(node, s) * (r - kRestLength[s]) / r * (d * d.transpose());
  }
  return sigma;  // node volume Δx³ = 1
}

void SpringNetwork::apply_dynamical_matrix(const NodeArrays& u, NodeArrays& out) const {
  LBMLSM_CHECK(u.size() == node_count_, "dynamical matrix: vector holds "
                                            << u.size() << " nodes, network has " << node_count_);
  out.resize(node_count_);
  dynamical_matrix_kernel(u, out, nullptr);
}

void SpringNetwork::dynamical_matrix_kernel(const NodeArrays& u, NodeArrays& out,
                                            double* block_dots) const {
  // Unit reference bond directions n_s; linearising Eq. (9) about |r| = r0 leaves only the
  // longitudinal part k n nᵀ of each spring (no pre-stress at the reference state).
  std::array<Eigen::Vector3d, kSlots> unit;
  for (int s = 0; s < kSlots; ++s) unit[s] = kSlotOffsets[s].cast<double>().normalized();
  const double k_over_m = spring_constant_ / node_mass_;
  const double* kh = half_constants_.empty() ? nullptr : half_constants_.data();
  const double inv_k = 1.0 / spring_constant_;
  const std::size_t n = node_count_;
  const bool parallel = n >= SpringNetwork::kMinParallelNodes;
  const Index blocks = static_cast<Index>((n + kForceBlock - 1) / kForceBlock);
  // Same blocked, slot-major gather as compute_spring_forces (deterministic, vectorised).
  // Optionally also the per-block partial sums of u·out (fixed blocks: thread-count independent).
#pragma omp parallel for schedule(static) if (parallel)
  for (Index b = 0; b < blocks; ++b) {
    const std::size_t i0 = static_cast<std::size_t>(b) * kForceBlock;
    const std::size_t len = std::min(kForceBlock, n - i0);
    double sx[kForceBlock], sy[kForceBlock], sz[kForceBlock];
    for (std::size_t l = 0; l < len; ++l) sx[l] = sy[l] = sz[l] = 0.0;
    for (int s = 0; s < kSlots; ++s) {
      const std::int32_t* nb = neighbours_.data() + s * n + i0;  // j == i: zero difference
      const double nx = unit[s].x(), ny = unit[s].y(), nz = unit[s].z();
#pragma omp simd
      for (std::size_t l = 0; l < len; ++l) {
        const std::int32_t j = nb[l];
        double proj =
            nx * (u.x[i0 + l] - u.x[j]) + ny * (u.y[i0 + l] - u.y[j]) + nz * (u.z[i0 + l] - u.z[j]);
        if (kh != nullptr) proj *= (kh[i0 + l] + kh[j]) * inv_k;  // k_ij / k
        sx[l] += proj * nx;
        sy[l] += proj * ny;
        sz[l] += proj * nz;
      }
    }
    double dot = 0.0;
    for (std::size_t l = 0; l < len; ++l) {
      const std::size_t i = i0 + l;
      out.x[i] = k_over_m * sx[l];
      out.y[i] = k_over_m * sy[l];
      out.z[i] = k_over_m * sz[l];
      dot += u.x[i] * out.x[i] + u.y[i] * out.y[i] + u.z[i] * out.z[i];
    }
    if (block_dots != nullptr) block_dots[b] = dot;
  }
}

double SpringNetwork::gershgorin_max_eigenvalue() const {
  std::array<Eigen::Vector3d, kSlots> unit;
  for (int s = 0; s < kSlots; ++s) unit[s] = kSlotOffsets[s].cast<double>().normalized();
  double bound = 0.0;
  for (std::size_t i = 0; i < node_count_; ++i) {
    // Row (i, α) of K: diagonal block K_ii = k Σ_j n nᵀ, off-diagonal blocks K_ij = −k n nᵀ.
    Eigen::Matrix3d diagonal_block = Eigen::Matrix3d::Zero();
    Eigen::Vector3d off_block_abs = Eigen::Vector3d::Zero();
    for (int s = 0; s < kSlots; ++s) {
      if (neighbour(i, s) == static_cast<std::int32_t>(i)) continue;
      const Eigen::Vector3d& e = unit[s];
      const double w = bond_constant(i, s) / spring_constant_;  // k_ij / k
      diagonal_block += w * (e * e.transpose());
      off_block_abs += w * e.cwiseAbs() * e.cwiseAbs().sum();  // Σ_β |n_α n_β|
    }
    for (int a = 0; a < 3; ++a) {
      const double row = diagonal_block.row(a).cwiseAbs().sum() + off_block_abs(a);
      bound = std::max(bound, row);
    }
  }
  return spring_constant_ * bound / node_mass_;
}

double SpringNetwork::lattice_max_eigenvalue() const {
  double scale_max = 1.0;  // k_max / k
  if (!scales_.empty()) scale_max = *std::max_element(scales_.begin(), scales_.end());
  return 12.0 * spring_constant_ * scale_max / node_mass_;
}

double SpringNetwork::estimate_max_eigenvalue(int iterations, double stop_at,
                                               int* iterations_used) const {
  LBMLSM_CHECK(iterations >= 1,
               "max eigenvalue estimate: iterations = " << iterations << " must be at least 1");
  // Lanczos on D = K/M. Deterministic start vector (hash of the component index), so the
  // estimate, like everything else here, is reproducible and thread-count independent: every
  // inner product is a sum of fixed-block partial sums combined serially in block order. The
  // loops are fused to two synchronisation points per iteration (matrix-vector product with
  // q·Dq; three-term update with |w|²) plus the normalisation, which matters on a loaded machine.
  const std::size_t n = node_count_;
  const bool parallel = n >= SpringNetwork::kMinParallelNodes;
  const Index blocks = static_cast<Index>((n + kForceBlock - 1) / kForceBlock);
  std::vector<double> partial(static_cast<std::size_t>(blocks));
  const auto combine = [&] {  // serial, fixed order
    double total = 0.0;
    for (const double p : partial) total += p;
    return total;
  };
  NodeArrays q, q_prev, w;
  q.resize(n);
  q_prev.resize(n);
  w.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    q.x[i] = unit_interval_hash(3 * i);
    q.y[i] = unit_interval_hash(3 * i + 1);
    q.z[i] = unit_interval_hash(3 * i + 2);
  }
  const double norm0 = std::sqrt(dot(q, q));
  for (std::size_t i = 0; i < n; ++i) {
    q.x[i] /= norm0;
    q.y[i] /= norm0;
    q.z[i] /= norm0;
  }
  std::vector<double> alpha, beta;
  // Largest eigenvalue of the Lanczos tridiagonal matrix T (its Ritz values) from
  // alpha[0, size) and beta[0, size − 1).
  const auto largest_ritz = [&alpha, &beta](std::size_t size) {
    const auto n_t = static_cast<Eigen::Index>(size);
    if (n_t == 1) return alpha[0];
    const Eigen::VectorXd diagonal = Eigen::Map<const Eigen::VectorXd>(alpha.data(), n_t);
    const Eigen::VectorXd sub = Eigen::Map<const Eigen::VectorXd>(beta.data(), n_t - 1);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver;
    solver.computeFromTridiagonal(diagonal, sub, Eigen::EigenvaluesOnly);
    LBMLSM_ASSERT(solver.info() == Eigen::Success);
    return solver.eigenvalues()(n_t - 1);  // sorted in increasing order
  };
  // How often the early stop is tested: T's eigenvalues cost O(m²), nothing against one
  // matrix-vector product of a large network (≈ 40 ms at paper scale).
  constexpr int kStopCheckEvery = 5;
  double beta_prev = 0.0;
  for (int m = 0; m < iterations; ++m) {
    dynamical_matrix_kernel(q, w, partial.data());
    const double a = combine();  // q·Dq
    alpha.push_back(a);
#pragma omp parallel for schedule(static) if (parallel)
    for (Index blk = 0; blk < blocks; ++blk) {
      const std::size_t i0 = static_cast<std::size_t>(blk) * kForceBlock;
      const std::size_t i1 = std::min(n, i0 + kForceBlock);
      double w2 = 0.0;
      for (std::size_t i = i0; i < i1; ++i) {
        w.x[i] -= a * q.x[i] + beta_prev * q_prev.x[i];
        w.y[i] -= a * q.y[i] + beta_prev * q_prev.y[i];
        w.z[i] -= a * q.z[i] + beta_prev * q_prev.z[i];
        w2 += w.x[i] * w.x[i] + w.y[i] * w.y[i] + w.z[i] * w.z[i];
      }
      partial[static_cast<std::size_t>(blk)] = w2;
    }
    const double b = std::sqrt(combine());
    // Invariant subspace found (tiny network or exhausted Krylov space): T is exact.
    if (m + 1 == iterations || !(b > 1e-12 * std::abs(a))) break;
    // T of m + 1 steps is complete (alpha[0..m], beta[0..m−1]); its extreme Ritz value only
    // grows from here on, so once it reaches stop_at the caller's answer is decided.
    if ((m + 1) % kStopCheckEvery == 0 && largest_ritz(alpha.size()) >= stop_at) break;
    beta.push_back(b);
    std::swap(q_prev, q);  // q_prev ← q
    const double inv_b = 1.0 / b;
    const Index nn = static_cast<Index>(n);
#pragma omp parallel for schedule(static) if (parallel)
    for (Index i = 0; i < nn; ++i) {
      q.x[i] = w.x[i] * inv_b;
      q.y[i] = w.y[i] * inv_b;
      q.z[i] = w.z[i] * inv_b;
    }
    beta_prev = b;
  }
  if (iterations_used != nullptr) *iterations_used = static_cast<int>(alpha.size());
  return largest_ritz(alpha.size());
}

}  // namespace lbmlsm::solid
