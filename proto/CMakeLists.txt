# lbmlsm::coupling — the only code that fluid_solver, solid_solver and coupler share:
# the protocol (coupling.proto), the scene schema (scenario.proto), scene loading,
# the ZeroMQ transport, error handling and the HDF5/JSON output helpers.
add_library(lbmlsm_coupling
  coupling.proto
  scenario.proto
  src/channel.cpp
  src/check.cpp
  src/checkpoint_file.cpp
  src/curve_auth.cpp  # (not in order: keeps a merge with src/coupling_message.cpp apart)
  src/command_line.cpp
  src/coupling_message.cpp
  src/field_series_file.cpp
  src/hdf5_attribute.cpp
  src/json_object.cpp
  src/participant.cpp
  src/scene.cpp
  src/scene_capabilities.cpp
  src/shared_segment.cpp
  src/time_series_file.cpp
  src/wire_checks.cpp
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

# Python modules for Python participants and tools (clients/python, scripts/lbmlsm conformance):
# generated at build time into <build>/python, which clients find through LBMLSM_BUILD_DIR
# (or LBMLSM_PYTHON_PATH). coupling_pb2 imports scenario_pb2 as a top-level module, so both go
# into the same directory.
set(LBMLSM_PYTHON_OUT ${CMAKE_BINARY_DIR}/python)
add_custom_command(
  OUTPUT ${LBMLSM_PYTHON_OUT}/coupling_pb2.py ${LBMLSM_PYTHON_OUT}/scenario_pb2.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${LBMLSM_PYTHON_OUT}
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
          --python_out=${LBMLSM_PYTHON_OUT} coupling.proto scenario.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/coupling.proto ${CMAKE_CURRENT_SOURCE_DIR}/scenario.proto
  COMMENT "Generating Python protocol modules in ${LBMLSM_PYTHON_OUT}")
add_custom_target(lbmlsm_python_proto ALL
  DEPENDS ${LBMLSM_PYTHON_OUT}/coupling_pb2.py ${LBMLSM_PYTHON_OUT}/scenario_pb2.py)
