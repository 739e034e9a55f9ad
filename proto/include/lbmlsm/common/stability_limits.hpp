#pragma once
/// @file stability_limits.hpp
/// The limits shared by the scene checks (validate_scene, before the run) and the run-time
/// guards of the two solvers (fluid_guards, solid_guards): one number each, so that a scene that
/// passes the check does not trip a guard at step 1. docs/stability.md gives the table.
#include <cmath>

namespace lbmlsm::limits {

/// c_f = 1/√3, the speed of sound of the D3Q19 lattice in lattice units (paper Sec. II A).
inline const double kFluidSoundSpeed = 1.0 / std::sqrt(3.0);

/// Mach number Ma = |u|/c_f above which the fluid guard warns (once): the lattice Boltzmann
/// equation recovers the incompressible Navier–Stokes equations up to density variations
/// δρ/ρ ~ Ma², i.e. 1 % at Ma = 0.1 — the accuracy the paper's comparisons assume.
constexpr double kMachWarn = 0.1;

/// Mach number above which the run is stopped: the second-order equilibrium (Eq. 4) drops
/// O(u³) terms, so the momentum flux is wrong by ~Ma² ≈ 16 % relative at Ma = 0.4 (no longer a
/// Navier–Stokes fluid), and the linear-stability domain of the collision shrinks towards Mach
/// numbers of a few tenths as λ → −2, i.e. at low viscosity (Sterling & Chen 1996; Lallemand &
/// Luo 2000). The
/// populations of f_eq themselves stay positive up to Ma = 1 (rest-frame minimum
/// a_i ρ (1/2 − 3u²/2) at e_i·u = −1/3), so 0.4 leaves a margin before that too.
constexpr double kMachStop = 0.4;

/// Largest spring strain |ℓ − ℓ0|/ℓ0 the solid guard accepts: the Hookean network (Eq. 8) is a
/// small-strain model of a linear-elastic solid; at 50 % strain a {110} spring can be shorter
/// than a {100} one (√2 · 0.5 < 1), so the lattice can fold and nodes can pass each other.
constexpr double kSpringStrainStop = 0.5;

/// Solid energy guard: kinetic + elastic energy may not exceed this multiple of
/// (initial energy + work done by the fluid and wall forces + kEnergyFloor).
constexpr double kEnergyGrowthFactor = 10.0;

/// Absolute floor (in M Δx²/Δt², per node) of the energy budget, so that a shell starting at
/// rest and unstrained (initial energy 0) does not trip the guard on round-off: 1e-12 per node
/// is ~1e12 times the round-off of the energy sum.
constexpr double kEnergyFloorPerNode = 1e-12;

}  // namespace lbmlsm::limits
