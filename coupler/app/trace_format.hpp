#pragma once
/// @file trace_format.hpp
/// The layout of a coupling trace (`scripts/lbmlsm run --record trace.h5`, docs/output.md),
/// shared by its writer (TraceRecorder, in the coupler) and its readers (TraceReader, the replay
/// driver), so that the two cannot disagree on a name. Also the small HDF5 helpers both use and
/// the flattening of observable messages into named columns.
///
/// Only distinct arrays are stored: the coupler forwards SolidState(n)'s positions and velocities
/// unchanged as FluidStep(n), and FluidForces(n)'s forces unchanged as SolidStep(n+1)'s
/// fluid_forces (zeros for n = 1), so every message that crossed the coupler is rebuilt from
/// /solid_state and /fluid_forces.
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

#include <google/protobuf/message.h>

#include "lbmlsm/common/hdf5_attribute.hpp"

namespace lbmlsm::coupler::trace {

inline constexpr const char* kFormat = "lbmlsm-trace";
inline constexpr int kFormatVersion = 1;

// Groups and datasets.
inline constexpr const char* kSteps = "steps";                      // group of per-step scalars
inline constexpr const char* kStep = "steps/step";                  // int64 [m]
inline constexpr const char* kWantObservables = "steps/want_observables";  // int64 [m], 0/1
inline constexpr const char* kSolidState = "solid_state";           // group
inline constexpr const char* kPositions = "solid_state/positions";  // float64 [m, n, 3]
inline constexpr const char* kVelocities = "solid_state/velocities";
inline constexpr const char* kSolidObservables = "solid_state/observables";  // float64 [m, k]
inline constexpr const char* kFluidForcesGroup = "fluid_forces";
inline constexpr const char* kForces = "fluid_forces/forces";       // float64 [m, n, 3]
inline constexpr const char* kFluidObservables = "fluid_forces/observables";
inline constexpr const char* kInterface = "interface";              // node ids etc., once
inline constexpr const char* kNodeIds = "interface/node_ids";
inline constexpr const char* kSetup = "setup";                      // serialized proto::Setup
inline constexpr const char* kReady = "ready";                      // serialized proto::Ready

/// "solid" / "fluid": the name of a role inside the trace (e.g. /setup/solid).
std::string role_key(bool solid);

/// The names of the scalar leaves of an observables message in field-number order; a nested
/// message (Vec3) contributes "name.x", "name.y", "name.z". Repeated fields are skipped.
std::vector<std::string> observable_columns(const google::protobuf::Descriptor& descriptor);
/// The values of those leaves (integers and booleans as float64, exact up to 2^53).
std::vector<double> flatten_observables(const google::protobuf::Message& message);

// HDF5 helpers (throw lbmlsm::Error naming the object on failure).
using ::lbmlsm::write_string_attribute;  // lbmlsm/common/hdf5_attribute.hpp
void write_int_attribute(hid_t object, const std::string& name, long long value);
void write_double_attribute(hid_t object, const std::string& name, double value);
bool has_attribute(hid_t object, const std::string& name);
std::string read_string_attribute(hid_t object, const std::string& name);
long long read_int_attribute(hid_t object, const std::string& name);
double read_double_attribute(hid_t object, const std::string& name);

/// A 1-D uint8 dataset holding `bytes` (a serialized message), deflate-compressed.
void write_bytes_dataset(hid_t parent, const std::string& name, const std::string& bytes,
                         const std::string& message_type);
std::string read_bytes_dataset(hid_t parent, const std::string& name);

/// Opens `path` read-only without HDF5 file locking (the trace may be live).
hid_t open_read_only(const std::string& path);

}  // namespace lbmlsm::coupler::trace
