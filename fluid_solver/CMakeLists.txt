# lbmlsm::fluid — D3Q19 lattice Boltzmann with Ladd's collision, node states and moving-wall
# link bounce-back (paper Sec. II A, II C, Appendix A) — and the fluid_solver process.
add_library(lbmlsm_fluid
  src/collision.cpp
  src/fast_fluid_lattice.cpp
  src/fast_fluid_moments.cpp
  src/fluid_guards.cpp
  src/fluid_lattice.cpp
  src/fluid_moments.cpp
  src/grid.cpp
  src/node_type.cpp
  src/reference_fluid_lattice.cpp
  src/relaxation.cpp
  src/shell_coupling.cpp
  src/shell_coupling_bricks.cpp
  src/shell_coupling_lists.cpp
  src/shell_coupling_refresh.cpp
  src/shell_coupling_mapping.cpp
  src/shell_coupling_node_groups.cpp
  src/shell_coupling_scan.cpp
)
add_library(lbmlsm::fluid ALIAS lbmlsm_fluid)
target_include_directories(lbmlsm_fluid PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lbmlsm_fluid PUBLIC lbmlsm::coupling Eigen3::Eigen OpenMP::OpenMP_CXX)
# Eqs. (13)/(16) must compute bit-identical squared distances in both passes (no FMA contraction).
set_source_files_properties(src/shell_coupling.cpp src/shell_coupling_bricks.cpp
                            src/shell_coupling_lists.cpp
                            src/shell_coupling_mapping.cpp src/shell_coupling_node_groups.cpp
                            src/shell_coupling_scan.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The two implementations of FluidLattice::fluid_moments() must round |j|² alike (bit-identical).
set_source_files_properties(src/fluid_moments.cpp src/fast_fluid_moments.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# ---- fluid_solver executable ---------------------------------------------------------------
# The process (app/): the only code where lbmlsm::fluid meets the protocol library.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/shell_coupling.cpp)
  add_executable(fluid_solver app/main.cpp app/fluid_process.cpp app/fluid_step_snapshot.cpp app/scene_box.cpp)
  target_link_libraries(fluid_solver PRIVATE lbmlsm::fluid lbmlsm::coupling OpenMP::OpenMP_CXX)
endif()
