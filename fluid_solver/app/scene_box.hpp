#pragma once
/// @file scene_box.hpp
/// The fluid lattice box of a scene and the guard that keeps a moving capsule inside it
/// (issue 10, "Moving capsules"; docs/scenarios.md, "The fluid box of a moving capsule").
///
/// The fluid is inside the shell, so the box only has to hold the shell's interface LSM nodes
/// (and their √3/2 cover) for the whole run. A capsule that travels is given a box that the
/// scene sizes from its motion (not a box that follows it): the travel of the shell's centre
/// over `steps` coupling steps is bounded a priori (CapsuleTravel), and the default box is the
/// cube around the shell extended by that travel, clipped at the wall.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lbmlsm/fluid/grid.hpp"
#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm::fluid {

/// A priori bound on how far the shell's centre of mass C(t) can move from C(0) during the
/// run, per axis and sign (lattice nodes, ≥ 0): C_d(t) − C_d(0) ∈ [−minus[d], plus[d]].
///
/// - PRESCRIBED TRANSLATION: d(t) = velocity·t exactly.
/// - Otherwise the shell starts at v_s = shell.initial_velocity and the fluid at v_f =
///   fluid.initial_velocity (default v_s). Without a wall the total momentum of shell + fluid is
///   conserved (the coupling exchanges it, Eqs. 14–16), so the centre of mass of the capsule
///   moves at V = (M_s v_s + M_f v_f)/(M_s + M_f), whose components lie between those of v_s and
///   v_f: travel ≤ max(0, ±v_s,d, ±v_f,d)·steps per axis and sign.
/// - With a wall (yz plane, force along x only) y and z as above (momentum conserved along
///   them). Along x every force is conservative (springs, the hard wall, the repulsive part of
///   the adhesive wall) or does negative work (viscosity, the adhesive attraction, which acts
///   only on nodes moving away), so ½ M |V|² ≤ the initial kinetic energy ≤ ½ M u², u =
///   max(|v_s|, |v_f|): |V_x| ≤ u, and the centre moves at most u·steps in either direction
///   (towards the wall it is stopped by the wall; the box is clipped there).
/// The bound covers the centre of mass; the shell's deformation about it is covered by
/// `fluid.padding`, and the run-time guard (check_inside_box) catches anything beyond.
struct CapsuleTravel {
  std::array<double, 3> plus{0, 0, 0}, minus{0, 0, 0};
  /// True when the centre's travel is known exactly (prescribed translation, or no wall and the
  /// fluid starting with the shell's velocity: uniform translation at v_s, momentum conserved).
  bool exact = false;
  /// The exact displacement after `steps` (when exact).
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
};

/// The shell's velocity at t = 0 as the scene sets it: prescribed.velocity for a PRESCRIBED
/// TRANSLATION, zero for another prescribed motion, else shell.initial_velocity.
Eigen::Vector3d shell_initial_velocity(const proto::Scenario& scenario);
/// The fluid's uniform initial velocity: fluid.initial_velocity if set, else the shell's
/// (shell_initial_velocity()): shell and enclosed fluid move together at t = 0.
Eigen::Vector3d fluid_initial_velocity(const proto::Scenario& scenario);

CapsuleTravel capsule_travel(const proto::Scenario& scenario);

/// The lattice box of a scene: `fluid.box` if given, else the cube around the shell with
/// `fluid.padding` nodes beyond the outer radius a (2(⌈a⌉ + padding) + 2 nodes per axis),
/// extended along each axis by the capsule's travel (capsule_travel(), rounded up to whole
/// nodes) and, towards a wall, by no more than to two nodes below the wall plane.
/// @throws SceneFieldError (fluid.box / fluid.padding) if the shell plus one node of margin does
///         not fit at t = 0, or, when its travel is exact, at the end of the run.
Grid scene_grid(const proto::Scenario& scenario);

/// Run-time guard, before each fluid step: every interface LSM node (3n packed positions) must
/// lie at least one node inside every face of the box, so that its √3/2 cover stays inside and
/// the fluid it encloses never reaches a face (where it would stream through the periodic face).
/// @throws lbmlsm::Error naming the step, the LSM node (node_ids[k]) and its position, the face
///         and the box span, and what to change in the scene.
void check_inside_box(const Grid& grid, const double* positions,
                      const std::vector<std::int64_t>& node_ids, std::int64_t step,
                      bool explicit_box);

}  // namespace lbmlsm::fluid
