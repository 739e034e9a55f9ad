# lbmlsm::coupling — the only code that fluid_solver, solid_solver and coupler share:
# the protocol (coupling.proto), the scene schema (scenario.proto), scene loading,
# the ZeroMQ transport, error handling and the HDF5/JSON output helpers.
add_library(lbmlsm_coupling
  coupling.proto
  scenario.proto
  src/channel.cpp
  src/check.cpp
  src/checkpoint_file.cpp
  src/command_line.cpp
  src/field_series_file.cpp
  src/json_object.cpp
  src/participant.cpp
  src/scene.cpp
  src/time_series_file.cpp
)
add_library(lbmlsm::coupling ALIAS lbmlsm_coupling)

set(LBMLSM_PROTO_OUT ${CMAKE_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${LBMLSM_PROTO_OUT}/lbmlsm/proto)
protobuf_generate(TARGET lbmlsm_coupling LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${LBMLSM_PROTO_OUT}/lbmlsm/proto)

target_include_directories(lbmlsm_coupling PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include
  ${LBMLSM_PROTO_OUT})
# HDF5 is public: time_series_file.hpp exposes hid_t.
target_link_libraries(lbmlsm_coupling PUBLIC protobuf::libprotobuf cppzmq Eigen3::Eigen HDF5::HDF5)
target_compile_definitions(lbmlsm_coupling PUBLIC LBMLSM_VERSION="${PROJECT_VERSION}")
