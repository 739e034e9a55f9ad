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
#include "sorted_unique.hpp"

namespace lbmlsm::fluid {

namespace {

constexpr int Q = D3Q19::Q;
// Below these sizes the loops run on one thread (OpenMP start-up would dominate).
constexpr std::int64_t kParallelNodes = 4096;
/// Nodes ahead that load() prefetches the caller's arrays.
constexpr std::int64_t kLoadAhead = 32;
// Created nodes per layer above which their Eq. (13) velocities (a cell-list query each) and
// densities are computed in parallel.
constexpr std::int64_t kParallelCreated = 64;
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
    // The caller's arrays are read in brick order (2 × 2 interleaved runs of the caller's node
    // order), and another process has just written them: without prefetching, the loop waits on
    // the velocity loads (perf annotate of the coupled run).
    if (j + kLoadAhead < n) {
      const std::int64_t ahead = order_[u + kLoadAhead];
      __builtin_prefetch(positions + 3 * ahead);
      if (velocities != nullptr) __builtin_prefetch(velocities + 3 * ahead);
    }
    const std::int64_t c = order_[u];  // the caller's index
    const std::size_t q = blocked_[u];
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
  const Index nx = grid_.nx(), nxy = Index{grid_.nx()} * grid_.ny();
  // Lattice index of corner 0 of a key's cell (it may lie outside the box, one node beyond a
  // face; the corners in the key's mask are inside): the cell decoded once per key (two 64-bit
  // divisions), then corner k is this + offset[k]. Decoding per corner (three divisions each)
  // cost ≈ 0.27 ms per step of `bench_classify --steps 150 --velocity -0.02` (coverage and
  // conversions 254–259 → 215–217 ms in all, same checksum).
  const auto base = [&](std::uint64_t key) {
    const std::uint64_t c = key >> 8, q = c / gx;
    const auto x = static_cast<Index>(c - q * gx) - 1, y = static_cast<Index>(q % gy) - 1;
    const auto z = static_cast<Index>(q / gy) - 1;
    return x + nx * y + nxy * z;
  };
  const Index offset[8] = {0, 1, nx, nx + 1, nxy, nxy + 1, nxy + nx, nxy + nx + 1};
  const auto corner = [&](Index b, int k) {
    const Index node = b + offset[k];
    LBMLSM_ASSERT(node >= 0 && node < grid_.size());
    return node;
  };
  for (const std::vector<CoverChange>& changes : cover_changes_) {
    for (const CoverChange& change : changes) {
      std::uint64_t& key = cover_key_[static_cast<std::size_t>(change.node)];
      const Index old_base = key != 0 ? base(key) : 0, new_base = change.key != 0 ? base(change.key) : 0;
      for (int k = 0; k < 8; ++k) {
        if (key & (std::uint64_t{1} << k)) {
          const Index node = corner(old_base, k);
          auto& count = cover_count_[static_cast<std::size_t>(node)];
          LBMLSM_ASSERT(count > 0);
          if (--count == 0) touched_.push_back(node);
        }
      }
      for (int k = 0; k < 8; ++k) {
        if (change.key & (std::uint64_t{1} << k)) {
          const Index node = corner(new_base, k);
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
  if (positions != built_.data()) std::copy(positions, positions + 3 * n, built_.begin());
#pragma omp parallel for schedule(static) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const std::int64_t c = order_[u];
    bx_[u] = positions[3 * c];
    by_[u] = positions[3 * c + 1];
    bz_[u] = positions[3 * c + 2];
  }
  build_cell_list();
  build_brick_list();
}

// Cell list, point queries (eq13_at) and the Verlet lists of the links: shell_coupling_lists.cpp.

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
  // The Verlet criterion: some node moved more than skin/2 since its build position. If few
  // nodes moved far, only they get new build positions and only the lists near them are made
  // again (shell_coupling_refresh.cpp); else all lists are rebuilt.
  const bool stale = max_d2 > 0.25 * skin_ * skin_;
  const bool refresh = stale && !rebuild_every_step_ && select_moved_nodes(positions);
  const bool rebuild = rebuild_every_step_ || (stale && !refresh);
  // The creation velocities below query the cell list: rebuild it first.
  if (rebuild) set_build_positions(positions);
  if (refresh) rebase_moved_nodes(positions);

  lap(report.seconds_input);

  // Reclassification (Sec. II C).
  touched_.clear();
  apply_coverage_changes();
  detail::sort_unique_nodes(touched_, grid_.size(), node_marks_);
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
    // The layer's densities and velocities read only fluid nodes of earlier layers and the
    // LSM nodes (eq13_at() is const, its scratch thread_local): one node per iteration, each
    // computed exactly as alone, so any thread count gives the same values.
    const auto created = static_cast<std::int64_t>(layer_.size());
    layer_density_.resize(layer_.size());
    layer_velocity_.resize(layer_.size());
    layer_found_.resize(layer_.size());
#pragma omp parallel for schedule(dynamic, 16) if (created > kParallelCreated)
    for (std::int64_t k = 0; k < created; ++k) {
      const auto u = static_cast<std::size_t>(k);
      layer_density_[u] = lattice_.mean_neighbour_density(layer_[u]);
      const Eigen::Vector3d r = grid_.position(layer_[u]);
      bool found = false;
      layer_velocity_[u] = eq13_at(r.x(), r.y(), r.z(), &found);
      layer_found_[u] = found ? 1 : 0;
    }
    for (std::size_t k = 0; k < layer_.size(); ++k) {
      const Eigen::Vector3d r = grid_.position(layer_[k]);
      LBMLSM_CHECK(layer_found_[k] != 0,
                   "ShellCoupling: the created fluid node at ("
                       << r.transpose() << ") has no interface LSM node within D = " << cutoff_
                       << " for its wall velocity (Eq. 13): D is too small");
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
    lattice_.update_geometry();  // keeps the links if no fluid node was created or destroyed
    report.geometry_changed = true;
  }
  lap(report.seconds_geometry);
  // Only with created or destroyed nodes can the link set change (a link joins a FLUID node to
  // a non-FLUID one); with SOLID <-> INACTIVE changes alone every link keeps its list, and its
  // group its union.
  const bool links_changed = report.created > 0 || report.destroyed > 0;
  if (rebuild) {
    rebuild_lists();
    report.neighbour_lists_rebuilt = true;
  } else if (refresh) {
    report.new_links = update_lists_for_new_links(links_changed, true);
    report.neighbour_lists_refreshed = true;
    report.rebased_nodes = static_cast<Index>(moved_.size());
    ++list_refreshes_;
  } else if (links_changed) {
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
