#pragma once
/// @file spring_network_detail.hpp
/// Constants shared by the SpringNetwork sources (construction, reference kernel, plane sweep,
/// energies): slot offsets and rest lengths, and the plane-sweep run split. Internal header.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <numbers>

#include "lbmlsm/solid/spring_network.hpp"

namespace lbmlsm::solid::detail {

using Index = std::int64_t;  // signed loop index for OpenMP

constexpr int kSlots = SpringNetwork::kSlots;

// Nodes per block of the force kernel: fixed (thread-count independent), a multiple of the SIMD
// width, and small enough that the block's force sums (3 × 128 doubles) stay in L1.
constexpr std::size_t kForceBlock = 128;

// Opposite pairs (2m, 2m+1), even member lexicographically positive (see slot_offsets()).
inline const std::array<Eigen::Vector3i, kSlots> kSlotOffsets = {
    Eigen::Vector3i(1, 0, 0),   Eigen::Vector3i(-1, 0, 0),  Eigen::Vector3i(0, 1, 0),
    Eigen::Vector3i(0, -1, 0),  Eigen::Vector3i(0, 0, 1),   Eigen::Vector3i(0, 0, -1),
    Eigen::Vector3i(1, 1, 0),   Eigen::Vector3i(-1, -1, 0), Eigen::Vector3i(1, -1, 0),
    Eigen::Vector3i(-1, 1, 0),  Eigen::Vector3i(1, 0, 1),   Eigen::Vector3i(-1, 0, -1),
    Eigen::Vector3i(1, 0, -1),  Eigen::Vector3i(-1, 0, 1),  Eigen::Vector3i(0, 1, 1),
    Eigen::Vector3i(0, -1, -1), Eigen::Vector3i(0, 1, -1),  Eigen::Vector3i(0, -1, 1)};

// Rest lengths |r_ij⁰| per slot: Δx for {100}, √2 Δx for {110}.
// clang-format off
constexpr std::array<double, kSlots> kRestLength = {
    1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
    std::numbers::sqrt2, std::numbers::sqrt2, std::numbers::sqrt2, std::numbers::sqrt2,
    std::numbers::sqrt2, std::numbers::sqrt2, std::numbers::sqrt2, std::numbers::sqrt2,
    std::numbers::sqrt2, std::numbers::sqrt2, std::numbers::sqrt2, std::numbers::sqrt2};
// clang-format on

// Added to |r|² before the square root so that an absent bond (j = i, r = 0 exactly) gives a
// finite factor (1 − r0/√tiny) that multiplies an exactly zero bond vector: its force is exactly
// zero without a branch. For any real bond |r|² ≫ 1e-284, so |r|² + tiny == |r|² exactly.
constexpr double kTinySquaredLength = 1.0e-300;

// Plane-sweep kernel (see spring_network.hpp). The 9 even (positive-direction) slots, split into
// the 4 whose neighbour lies in the same x = const plane and the 5 whose neighbour lies in the
// next plane (x + 1).
constexpr std::array<int, 4> kInPlaneSlots = {2, 4, 14, 16};  // (0,1,0) (0,0,1) (0,1,1) (0,1,-1)
constexpr std::array<int, 5> kUpSlots = {0, 6, 8, 10, 12};    // (1,0,0) (1,±1,0) (1,0,±1)
// Longest bond run (longer ones are split): bounds the stack buffer of run_overlapping().
constexpr std::int32_t kMaxRun = 256;

}  // namespace lbmlsm::solid::detail
