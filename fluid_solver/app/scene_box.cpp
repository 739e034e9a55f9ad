#include "scene_box.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/scene.hpp"
#include "lbmlsm/common/vec3.hpp"

namespace lbmlsm::fluid {

namespace {

constexpr char kAxis[] = {'x', 'y', 'z'};

/// Whole nodes that cover a travel of `t` nodes (a product like 0.02 × 3000 may round to just
/// above an integer; the 1e-9 keeps it from costing a whole plane of nodes).
int whole_nodes(double t) { return t > 0 ? static_cast<int>(std::ceil(t - 1e-9)) : 0; }

double outer_radius(const proto::Shell& shell) { return shell.middle_radius() + 0.5 * shell.thickness(); }

/// Refuses a shell centred at `center` (outer radius a) that does not fit, with one node of margin
/// at every face (the box is periodic: a shell touching a face would meet its own image).
void check_shell_fits(const Eigen::Vector3d& origin, const std::array<int, 3>& n,
                      const Eigen::Vector3d& center, double a, const std::string& when,
                      const std::string& remedy) {
  for (int d = 0; d < 3; ++d) {
    const double low = origin[d], high = origin[d] + n[static_cast<std::size_t>(d)] - 1;
    if (center[d] - a < low + 1 || center[d] + a > high - 1) {
      std::ostringstream s;
      s << "the shell (centre " << kAxis[d] << " = " << center[d] << when << ", outer radius a = " << a
        << ") does not fit in the fluid box along " << kAxis[d] << ": the box spans [" << low << ", "
        << high << "] and the shell needs [" << center[d] - a - 1 << ", " << center[d] + a + 1
        << "] (one node of margin); " << remedy;
      throw SceneFieldError({"fluid", "box"}, s.str());
    }
  }
}

}  // namespace

Eigen::Vector3d shell_initial_velocity(const proto::Scenario& scenario) {
  const proto::Shell& shell = scenario.shell();
  if (shell.model() == proto::PRESCRIBED) {
    return shell.prescribed().kind() == proto::PrescribedMotion::TRANSLATION
               ? to_eigen(shell.prescribed().velocity())
               : Eigen::Vector3d::Zero();
  }
  return to_eigen(shell.initial_velocity());
}

Eigen::Vector3d fluid_initial_velocity(const proto::Scenario& scenario) {
  const proto::Fluid& f = scenario.fluid();
  return f.has_initial_velocity() ? to_eigen(f.initial_velocity()) : shell_initial_velocity(scenario);
}

CapsuleTravel capsule_travel(const proto::Scenario& scenario) {
  CapsuleTravel travel;
  const auto steps = static_cast<double>(scenario.steps());
  const proto::Shell& shell = scenario.shell();
  const Eigen::Vector3d vs = shell_initial_velocity(scenario);
  if (shell.model() == proto::PRESCRIBED) {
    // x_i(t) = C + s(t)(X_i − C) + d(t): the fluid cannot move the shell.
    for (int d = 0; d < 3; ++d) {
      travel.plus[static_cast<std::size_t>(d)] = std::max(0.0, vs[d] * steps);
      travel.minus[static_cast<std::size_t>(d)] = std::max(0.0, -vs[d] * steps);
    }
    travel.exact = true;
    travel.displacement = vs * steps;
    return travel;
  }
  const Eigen::Vector3d vf = scenario.has_fluid() ? fluid_initial_velocity(scenario) : vs;
  // Free (or lateral to the wall): momentum conservation, V between v_s and v_f per component.
  for (int d = 0; d < 3; ++d) {
    travel.plus[static_cast<std::size_t>(d)] = std::max({0.0, vs[d], vf[d]}) * steps;
    travel.minus[static_cast<std::size_t>(d)] = std::max({0.0, -vs[d], -vf[d]}) * steps;
  }
  if (scenario.has_wall()) {
    // Along the wall normal: energy, |V_x| ≤ u = max(|v_s|, |v_f|), either direction.
    const double u = std::max(vs.norm(), vf.norm());
    travel.plus[0] = travel.minus[0] = u * steps;
  }
  travel.exact = !scenario.has_wall() && vs == vf;
  if (travel.exact) travel.displacement = vs * steps;
  return travel;
}

Grid scene_grid(const proto::Scenario& scenario) {
  const proto::Shell& shell = scenario.shell();
  const proto::Fluid& fluid = scenario.fluid();
  const Eigen::Vector3d center = to_eigen(shell.center());
  const double a = outer_radius(shell);
  const CapsuleTravel travel = capsule_travel(scenario);
  Eigen::Vector3d origin;
  std::array<int, 3> n{};
  if (fluid.has_box()) {
    const proto::Box& box = fluid.box();
    origin = to_eigen(box.origin());
    n = {box.nx(), box.ny(), box.nz()};
    for (int d = 0; d < 3; ++d) {
      const char* name[] = {"nx", "ny", "nz"};
      if (n[static_cast<std::size_t>(d)] < 3)
        throw SceneFieldError({"fluid", "box", name[d]},
                              std::string("fluid.box.") + name[d] + " = " +
                                  std::to_string(n[static_cast<std::size_t>(d)]) + " must be >= 3");
    }
  } else {
    if (fluid.padding() < 1)
      throw SceneFieldError({"fluid", "padding"}, "fluid.padding = " + std::to_string(fluid.padding()) +
                                                      " must be >= 1");
    const int half = static_cast<int>(std::ceil(a)) + fluid.padding();
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      const double cube_low = std::floor(center[d]) - half, cube_high = std::floor(center[d]) + half + 1;
      double low = cube_low - whole_nodes(travel.minus[u]);
      const double high = cube_high + whole_nodes(travel.plus[u]);
      if (d == 0 && scenario.has_wall()) {
        // The shell cannot pass the wall (and the fluid is inside the shell): two nodes below
        // the wall plane hold every LSM node the wall lets through with the guard's margin.
        const double wall_low = std::floor(scenario.wall().position()) - 2;
        low = std::max(low, std::min(cube_low, wall_low));
      }
      origin[d] = low;
      n[u] = static_cast<int>(high - low) + 1;
    }
  }
  const std::string remedy = fluid.has_box()
                                 ? "enlarge fluid.box or move the shell"
                                 : "enlarge fluid.padding or move the shell";
  check_shell_fits(origin, n, center, a, "", remedy);
  if (travel.exact && travel.displacement != Eigen::Vector3d::Zero()) {
    std::ostringstream when;
    when << " after the run: the capsule translates by (" << travel.displacement.x() << ", "
         << travel.displacement.y() << ", " << travel.displacement.z() << ") in " << scenario.steps()
         << " steps";
    check_shell_fits(origin, n, center + travel.displacement, a, when.str(),
                     "enlarge fluid.box along the motion, run fewer steps, or drop fluid.box (the "
                     "default box is sized from the motion)");
  }
  return Grid(n[0], n[1], n[2], origin);
}

void check_inside_box(const Grid& grid, const double* positions,
                      const std::vector<std::int64_t>& node_ids, std::int64_t step, bool explicit_box) {
  const Eigen::Vector3d low = grid.origin();
  const Eigen::Vector3d high = low + Eigen::Vector3d(grid.nx() - 1, grid.ny() - 1, grid.nz() - 1);
  const auto n = node_ids.size();
  for (std::size_t k = 0; k < n; ++k) {
    for (int d = 0; d < 3; ++d) {
      const double x = positions[3 * k + static_cast<std::size_t>(d)];
      if (x >= low[d] + 1 && x <= high[d] - 1) continue;
      const bool up = x > high[d] - 1;
      std::ostringstream s;
      s << "the capsule leaves the fluid box at step " << step << ": interface LSM node "
        << node_ids[k] << " at (" << positions[3 * k] << ", " << positions[3 * k + 1] << ", "
        << positions[3 * k + 2] << ") is within one node of the box face " << kAxis[d] << " = "
        << (up ? high[d] : low[d]) << " (moving " << (up ? "+" : "-") << kAxis[d]
        << "; the box spans " << kAxis[d] << " in [" << low[d] << ", " << high[d]
        << "]); beyond it the shell's cover would leave the box and the fluid would stream through "
           "the periodic face. ";
      if (explicit_box)
        s << "Enlarge fluid.box along " << kAxis[d] << " (or drop fluid.box: the default box is "
          << "sized from the motion), or run fewer steps";
      else
        s << "The default box covers the centre's travel bound (docs/scenarios.md); the shell "
             "deformed beyond fluid.padding: enlarge fluid.padding or give fluid.box";
      LBMLSM_CHECK(false, s.str());
    }
  }
}

}  // namespace lbmlsm::fluid
