#include "lbmlsm/fluid/fluid_lattice.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/collision.hpp"
#include "sorted_unique.hpp"

namespace lbmlsm::fluid {

namespace {
// Below this many links the incremental update's copy runs on one thread.
constexpr std::int64_t kParallelLinks = 16384;

Eigen::Vector3d velocity_vector(int i) {
  const auto& e = D3Q19::e[static_cast<std::size_t>(i)];
  return Eigen::Vector3d(e[0], e[1], e[2]);
}

/// The link from the fluid node `node` at r in direction i to the non-fluid node `wall`, its
/// boundary node half-way: r_b = r + e_i/2 (Eq. 12). The one construction of the full and the
/// incremental rebuilds, so that both give the same links.
BoundaryLink wall_link(Index node, const Eigen::Vector3d& r, int i, Index wall) {
  BoundaryLink link;
  link.node = node;
  link.direction = i;
  link.wall_node = wall;
  link.midpoint = r + 0.5 * velocity_vector(i);
  return link;
}
}  // namespace

FluidLattice::FluidLattice(const Grid& grid, double reference_density,
                           const RelaxationParameters& relaxation)
    : grid_(grid),
      reference_density_(reference_density),
      relaxation_(relaxation),
      node_types_(static_cast<std::size_t>(grid.size()), NodeType::FLUID),
      fluid_count_(grid.size()) {
  LBMLSM_CHECK(std::isfinite(reference_density) && reference_density > 0.0,
               "fluid reference density rho_0 = " << reference_density << " must be positive");
  LBMLSM_CHECK(relaxation.lambda > -2.0 && relaxation.lambda < 0.0 &&
                   relaxation.lambda_bulk > -2.0 && relaxation.lambda_bulk < 0.0,
               "relaxation eigenvalues lambda = " << relaxation.lambda
                                                  << ", lambda_B = " << relaxation.lambda_bulk
                                                  << " must both lie in (-2, 0) (Appendix A)");
}

FluidLattice::~FluidLattice() = default;

void FluidLattice::check_fluid(Index node, const char* what) const {
  LBMLSM_CHECK(node >= 0 && node < grid_.size(), what << ": node " << node
                                                      << " is outside the lattice of "
                                                      << grid_.size() << " nodes");
  LBMLSM_CHECK(node_type(node) == NodeType::FLUID,
               what << ": node " << node << " is " << to_string(node_type(node)) << ", not fluid");
}

void FluidLattice::set_node_type(Index node, NodeType type) {
  LBMLSM_CHECK(node >= 0 && node < grid_.size(),
               "set_node_type: node " << node << " is outside the lattice");
  const NodeType old = node_type(node);
  if (old == type) return;
  geometry_up_to_date_ = false;
  if (old == NodeType::FLUID || type == NodeType::FLUID) fluid_set_changed_ = true;
  note_type_change(node);
  node_types_[static_cast<std::size_t>(node)] = type;
  if (type == NodeType::FLUID) {
    ++fluid_count_;
    set_equilibrium(node, reference_density_, Eigen::Vector3d::Zero());
  } else if (old == NodeType::FLUID) {
    --fluid_count_;
  }
}

MassMomentum FluidLattice::convert_to_fluid(Index node, double density,
                                            const Eigen::Vector3d& velocity) {
  LBMLSM_CHECK(node >= 0 && node < grid_.size(),
               "convert_to_fluid: node " << node << " is outside the lattice");
  LBMLSM_CHECK(node_type(node) != NodeType::FLUID,
               "convert_to_fluid: node " << node << " is already fluid");
  LBMLSM_CHECK(std::isfinite(density) && density > 0.0,
               "convert_to_fluid: density " << density << " must be positive");
  geometry_up_to_date_ = false;
  fluid_set_changed_ = true;
  note_type_change(node);
  node_types_[static_cast<std::size_t>(node)] = NodeType::FLUID;
  ++fluid_count_;
  // Sec. II C: the new node gets the equilibrium distribution of Eq. (3).
  set_equilibrium(node, density, velocity);
  return {density, density * velocity};
}

MassMomentum FluidLattice::convert_to_solid(Index node) {
  check_fluid(node, "convert_to_solid");
  MassMomentum removed{density(node), momentum(node)};
  geometry_up_to_date_ = false;
  fluid_set_changed_ = true;
  note_type_change(node);
  node_types_[static_cast<std::size_t>(node)] = NodeType::SOLID;
  --fluid_count_;
  return removed;
}

double FluidLattice::mean_neighbour_density(Index node) const {
  double sum = 0.0;
  int count = 0;
  for (int i = 1; i < D3Q19::Q; ++i) {
    const Index n = grid_.neighbour(node, i);
    if (node_type(n) == NodeType::FLUID) {
      sum += density(n);
      ++count;
    }
  }
  return count > 0 ? sum / count : reference_density_;
}

void FluidLattice::note_type_change(Index node) {
  if (pending_overflow_) return;
  // Beyond this many changes a full pass over the box is as cheap as the incremental update.
  const auto limit = static_cast<std::size_t>(std::max<Index>(1024, grid_.size() / 64));
  if (pending_changes_.size() >= limit) {
    pending_overflow_ = true;
    pending_changes_.clear();
    return;
  }
  pending_changes_.push_back(node);
}

void FluidLattice::on_geometry_changed_incremental(const std::vector<Index>& /*changed_nodes*/) {
  on_geometry_changed();
}

void FluidLattice::neighbours(int x, int y, int z, Index* out) const {
  const int nx = grid_.nx(), ny = grid_.ny(), nz = grid_.nz();
  for (int i = 1; i < D3Q19::Q; ++i) {
    const auto& e = D3Q19::e[static_cast<std::size_t>(i)];
    int a = x + e[0], b = y + e[1], c = z + e[2];
    a = a < 0 ? a + nx : (a >= nx ? a - nx : a);
    b = b < 0 ? b + ny : (b >= ny ? b - ny : b);
    c = c < 0 ? c + nz : (c >= nz ? c - nz : c);
    out[i] = Index{a} + Index{nx} * (Index{b} + Index{ny} * Index{c});
  }
}

void FluidLattice::rebuild_links_full() {
  links_.clear();
  std::array<Index, D3Q19::Q> nb{};
  const int nx = grid_.nx(), ny = grid_.ny(), nz = grid_.nz();
  Index node = 0;
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y) {
      for (int x = 0; x < nx; ++x, ++node) {
        if (node_type(node) != NodeType::FLUID) continue;
        neighbours(x, y, z, nb.data());
        const Eigen::Vector3d r = grid_.origin() + Eigen::Vector3d(x, y, z);
        for (int i = 1; i < D3Q19::Q; ++i) {
          const Index wall = nb[static_cast<std::size_t>(i)];
          if (node_type(wall) == NodeType::FLUID) continue;
          links_.push_back(wall_link(node, r, i, wall));
        }
      }
    }
  }
}

void FluidLattice::rebuild_links_incremental() {
  // A link (r, i) depends on the types of r and r + e_i only: it can have changed only if r is
  // a changed node or a neighbour of one. Those nodes' links are rebuilt, all others kept, and
  // the two sorted lists merged, so the result equals a full rebuild.
  affected_.clear();
  std::array<Index, D3Q19::Q> nb{};
  for (const Index node : pending_changes_) {
    const auto c = grid_.coordinates(node);
    neighbours(c[0], c[1], c[2], nb.data());
    affected_.push_back(node);
    for (int i = 1; i < D3Q19::Q; ++i) affected_.push_back(nb[static_cast<std::size_t>(i)]);
  }
  detail::sort_unique_nodes(affected_, grid_.size(), node_marks_);

  // First, O(affected nodes): the affected nodes' links (fresh_parts_) and the plan of the
  // merged list as runs, each a copy of old links or of fresh ones, made by the threads over
  // contiguous pieces of affected_ (each piece's first kept run starts after the old links of
  // the node before it). Then the runs are written in parallel over equal ranges of the
  // output. The list is the largest array touched here (96 B per link, 14 MB at paper scale):
  // a serial walk and copy of it was ≈ 1.3 ms of every change step after the impact's contact,
  // and the plan alone, on one thread, ≈ 0.5 ms of cache misses (docs/performance.md,
  // postcontact round). Any thread count gives the same list and origins.
  const std::vector<BoundaryLink>& old = scratch_links_;
  const auto affected = static_cast<std::int64_t>(affected_.size());
  const int plan_threads = affected > 256 ? std::max(1, omp_get_max_threads()) : 1;
  if (static_cast<int>(fresh_parts_.size()) < plan_threads)
    fresh_parts_.resize(static_cast<std::size_t>(plan_threads));
  if (static_cast<int>(run_parts_.size()) < plan_threads)
    run_parts_.resize(static_cast<std::size_t>(plan_threads));
  const auto node_below = [](const BoundaryLink& link, Index node) { return link.node < node; };
  int plan_parts = 1;
#pragma omp parallel num_threads(plan_threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
#pragma omp single
    plan_parts = nt;
    const std::int64_t k0 = affected * t / nt, k1 = affected * (t + 1) / nt;
    FreshLinks& fresh = fresh_parts_[static_cast<std::size_t>(t)];
    std::vector<LinkRun>& runs = run_parts_[static_cast<std::size_t>(t)];
    fresh.links.clear();
    fresh.origins.clear();
    runs.clear();
    const auto add_run = [&runs, t](std::size_t from, std::size_t count, bool is_fresh) {
      if (count > 0) runs.push_back(LinkRun{0, from, count, is_fresh ? t : -1});
    };
    std::array<Index, D3Q19::Q> nbs{};
    std::size_t o = 0;
    if (k0 > 0)  // after the old links of the node before this piece
      o = static_cast<std::size_t>(
          std::lower_bound(old.begin(), old.end(), affected_[static_cast<std::size_t>(k0 - 1)] + 1,
                           node_below) -
          old.begin());
    for (std::int64_t k = k0; k < k1; ++k) {
      const Index node = affected_[static_cast<std::size_t>(k)];
      // The node's old links by a galloping search from the previous node's: a walk through
      // the old list read its 96 B per link, and a bisection over the rest of the list missed
      // the cache at each probe (the affected nodes come in clusters around each changed node).
      const std::size_t kept_begin = o;
      std::size_t step = 1, hi = o;
      while (hi < old.size() && old[hi].node < node) {
        o = hi + 1;
        hi = o + step;
        step *= 2;
      }
      hi = std::min(hi, old.size());
      o = static_cast<std::size_t>(
          std::lower_bound(old.begin() + static_cast<std::ptrdiff_t>(o),
                           old.begin() + static_cast<std::ptrdiff_t>(hi), node, node_below) -
          old.begin());
      add_run(kept_begin, o - kept_begin, false);
      const std::size_t old_begin = o;
      while (o < old.size() && old[o].node == node) ++o;
      if (node_type(node) != NodeType::FLUID) continue;
      const auto c = grid_.coordinates(node);
      neighbours(c[0], c[1], c[2], nbs.data());
      const Eigen::Vector3d r = grid_.origin() + Eigen::Vector3d(c[0], c[1], c[2]);
      const std::size_t fresh_begin = fresh.links.size();
      std::size_t match = old_begin;
      for (int i = 1; i < D3Q19::Q; ++i) {
        const Index wall = nbs[static_cast<std::size_t>(i)];
        if (node_type(wall) == NodeType::FLUID) continue;
        fresh.links.push_back(wall_link(node, r, i, wall));
        while (match < o && old[match].direction < i) ++match;
        fresh.origins.push_back(match < o && old[match].direction == i ? static_cast<Index>(match)
                                                                       : Index{-1});
      }
      add_run(fresh_begin, fresh.links.size() - fresh_begin, true);
    }
    if (t == nt - 1) add_run(o, old.size() - o, false);
  }
  // The pieces' runs in order, with their output positions.
  link_runs_.clear();
  std::size_t out = 0;
  for (int t = 0; t < plan_parts; ++t) {
    for (LinkRun run : run_parts_[static_cast<std::size_t>(t)]) {
      run.out = out;
      out += run.count;
      link_runs_.push_back(run);
    }
  }

  // links_ holds the list of two updates ago (update_geometry() swaps the two arrays), about as
  // long: resizing it constructs only the difference, where clear() and a resize (or push_back)
  // wrote every element once more before the copy.
  // Growth beyond the capacity: a fresh array with room (a resize would copy the stale links).
  if (links_.capacity() < out) {
    links_.clear();
    links_.reserve(out + out / 8);
  }
  if (link_origins_.capacity() < out) {
    link_origins_.clear();
    link_origins_.reserve(out + out / 8);
  }
  links_.resize(out);
  link_origins_.resize(out);
  const auto total = static_cast<std::int64_t>(out);
  const int threads = total > kParallelLinks ? std::max(1, omp_get_max_threads()) : 1;
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const auto lo = static_cast<std::size_t>(total * t / nt);
    const auto hi = static_cast<std::size_t>(total * (t + 1) / nt);
    // The first run that ends after lo (runs are ordered by output position).
    auto run = std::upper_bound(link_runs_.begin(), link_runs_.end(), lo,
                                [](std::size_t v, const LinkRun& r) { return v < r.out + r.count; });
    for (; run != link_runs_.end() && run->out < hi; ++run) {
      const std::size_t a = std::max(lo, run->out), b = std::min(hi, run->out + run->count);
      if (run->part >= 0) {
        const FreshLinks& fresh = fresh_parts_[static_cast<std::size_t>(run->part)];
        for (std::size_t k = a; k < b; ++k) {
          const std::size_t f = run->from + (k - run->out);
          links_[k] = fresh.links[f];
          link_origins_[k] = fresh.origins[f];
        }
      } else {
        // Kept links with wall velocity and force reset (update_geometry()'s contract) in the
        // same pass.
        for (std::size_t k = a; k < b; ++k) {
          const std::size_t f = run->from + (k - run->out);
          BoundaryLink link = old[f];
          link.wall_velocity.setZero();
          link.force.setZero();
          links_[k] = link;
          link_origins_[k] = static_cast<Index>(f);
        }
      }
    }
  }
}

void FluidLattice::update_geometry(GeometryUpdate mode) {
  const bool incremental = mode == GeometryUpdate::Automatic && !pending_overflow_;
  if (incremental && !fluid_set_changed_) {
    // Only non-fluid nodes changed type (SOLID <-> INACTIVE, e.g. the vacuum side of a moving
    // shell): a link (r, i) exists iff r is FLUID and r + e_i is not (Eq. 12 bounces back off
    // both alike), so the list is the one an incremental rebuild would make, link for link, and
    // the kernel's lists depend only on which nodes are fluid. Keep both; reset the links as
    // any update does.
    for (BoundaryLink& link : links_) {
      link.wall_velocity.setZero();
      link.force.setZero();
    }
    link_origins_.resize(links_.size());
    std::iota(link_origins_.begin(), link_origins_.end(), Index{0});
    last_update_incremental_ = true;
    pending_changes_.clear();
    geometry_up_to_date_ = true;
    return;
  }
  std::swap(links_, scratch_links_);  // scratch_links_ = the previous list
  if (incremental) {
    rebuild_links_incremental();  // resets wall velocities and forces
    detail::sort_unique_nodes(pending_changes_, grid_.size(), node_marks_);
    on_geometry_changed_incremental(pending_changes_);
  } else {
    links_.clear();
    link_origins_.clear();
    rebuild_links_full();
    // Origins by a merge of the two lists, both sorted by (node, direction).
    const std::vector<BoundaryLink>& old = scratch_links_;
    std::size_t o = 0;
    for (const BoundaryLink& link : links_) {
      while (o < old.size() && (old[o].node < link.node ||
                                (old[o].node == link.node && old[o].direction < link.direction)))
        ++o;
      link_origins_.push_back(o < old.size() && old[o].node == link.node &&
                                      old[o].direction == link.direction
                                  ? static_cast<Index>(o)
                                  : Index{-1});
    }
    on_geometry_changed();
  }
  last_update_incremental_ = incremental;
  pending_changes_.clear();
  pending_overflow_ = false;
  fluid_set_changed_ = false;
  geometry_up_to_date_ = true;
  ++geometry_version_;
}

std::vector<BoundaryLink>& FluidLattice::boundary_links() {
  LBMLSM_CHECK(geometry_up_to_date_,
               "boundary_links(): node types changed; call update_geometry() first");
  return links_;
}

const std::vector<BoundaryLink>& FluidLattice::boundary_links() const {
  LBMLSM_CHECK(geometry_up_to_date_,
               "boundary_links(): node types changed; call update_geometry() first");
  return links_;
}

void FluidLattice::set_wall_velocities(
    const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& velocity) {
  for (BoundaryLink& link : boundary_links()) link.wall_velocity = velocity(link.midpoint);
}

Eigen::Vector3d FluidLattice::total_boundary_force() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const BoundaryLink& link : boundary_links()) sum += link.force;
  return sum;
}

void FluidLattice::set_equilibrium(Index node, double density, const Eigen::Vector3d& velocity) {
  std::array<double, D3Q19::Q> f{};
  equilibrium(density, velocity, f.data());
  set_distributions(node, f.data());
}

double FluidLattice::density(Index node) const {
  std::array<double, D3Q19::Q> f{};
  get_distributions(node, f.data());
  double rho = 0.0;
  for (double v : f) rho += v;
  return rho;
}

Eigen::Vector3d FluidLattice::momentum(Index node) const {
  std::array<double, D3Q19::Q> f{};
  get_distributions(node, f.data());
  return moments(f.data()).momentum;
}

Eigen::Vector3d FluidLattice::velocity(Index node) const {
  std::array<double, D3Q19::Q> f{};
  get_distributions(node, f.data());
  const Moments m = moments(f.data());
  return m.momentum / m.density;
}

double FluidLattice::total_mass() const {
  double sum = 0.0;
  for (Index node = 0; node < grid_.size(); ++node) {
    if (node_type(node) == NodeType::FLUID) sum += density(node);
  }
  return sum;
}

Eigen::Vector3d FluidLattice::total_momentum() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (Index node = 0; node < grid_.size(); ++node) {
    if (node_type(node) == NodeType::FLUID) sum += momentum(node);
  }
  return sum;
}

void FluidLattice::restore_time(std::int64_t time) {
  LBMLSM_CHECK(time >= 0, "restore_time(" << time << "): the time must be >= 0");
  time_ = time;
  on_time_restored();
}

void FluidLattice::step() {
  LBMLSM_CHECK(geometry_up_to_date_,
               "step(): node types changed since the last update_geometry(); call it first");
  do_step();
  ++time_;
}

FluidMoments FluidLattice::step_with_moments() {
  LBMLSM_CHECK(geometry_up_to_date_,
               "step(): node types changed since the last update_geometry(); call it first");
  FluidMoments moments;
  const bool fused = do_step_with_moments(moments);
  ++time_;
  if (!fused) moments = fluid_moments();
  return moments;
}

bool FluidLattice::do_step_with_moments(FluidMoments& /*moments*/) {
  do_step();
  return false;
}

}  // namespace lbmlsm::fluid
