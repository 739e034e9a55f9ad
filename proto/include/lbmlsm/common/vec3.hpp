#pragma once
/// @file vec3.hpp
/// Conversions between the protocol's Vec3 message and Eigen vectors, for the participants.
#include <Eigen/Core>

#include "lbmlsm/proto/scenario.pb.h"

namespace lbmlsm {

inline Eigen::Vector3d to_eigen(const proto::Vec3& v) { return {v.x(), v.y(), v.z()}; }

inline void set_vec3(proto::Vec3* out, const Eigen::Vector3d& v) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

}  // namespace lbmlsm
