#pragma once
/// @file d3q19.hpp
/// The D3Q19 velocity set of the paper (Sec. II A): one rest velocity, the six {100} and the
/// twelve {110} directions of a simple cubic lattice, with Δx = Δt = 1.
#include <array>

namespace lbmlsm::fluid {

/// Lattice constants of D3Q19 (paper Sec. II A, Eq. 3).
///
/// Ordering: 0 is the rest velocity; directions come in opposite pairs (2m−1, 2m), so that
/// opposite(i) = i + 1 for odd i and i − 1 for even i > 0. The pairing is relied on nowhere
/// except in `opposite`, which is a table.
struct D3Q19 {
  /// Number of discrete velocities.
  static constexpr int Q = 19;

  /// The velocities e_i (integer lattice vectors).
  static constexpr std::array<std::array<int, 3>, Q> e = {{
      {0, 0, 0},                                                              // 0
      {1, 0, 0}, {-1, 0, 0},  {0, 1, 0},  {0, -1, 0}, {0, 0, 1}, {0, 0, -1},  // 1–6
      {1, 1, 0}, {-1, -1, 0}, {1, -1, 0}, {-1, 1, 0},                         // 7–10
      {1, 0, 1}, {-1, 0, -1}, {1, 0, -1}, {-1, 0, 1},                         // 11–14
      {0, 1, 1}, {0, -1, -1}, {0, 1, -1}, {0, -1, 1},                         // 15–18
  }};

  /// The weights a_i of Eq. (3): 1/3 (rest), 1/18 ({100}), 1/36 ({110}).
  static constexpr std::array<double, Q> a = {
      1.0 / 3.0,  1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0,
      1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0,
      1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0};

  /// Index k of the velocity opposite to i (e_k = −e_i), the "k" of Eq. (12).
  static constexpr std::array<int, Q> opposite = {0, 2,  1,  4,  3,  6,  5,  8,  7, 10,
                                                  9, 12, 11, 14, 13, 16, 15, 18, 17};

  /// Squared isothermal speed of sound c_f² = c²/3 with c = Δx/Δt = 1 (Eq. 3).
  static constexpr double cs2 = 1.0 / 3.0;
};

}  // namespace lbmlsm::fluid
