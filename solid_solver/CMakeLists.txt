# lbmlsm::solid (lattice spring model, paper Sec. II B) and the solid_solver process.

# ---- lbmlsm::solid: the lattice spring library (no process code, no networking) ----
add_library(lbmlsm_solid
  src/node_arrays.cpp
  src/shell_lattice.cpp
  src/solid_guards.cpp
  src/spring_network.cpp
  src/spring_network_sweep.cpp
  src/spring_network_verlet.cpp
  src/lattice_spring_solver.cpp
  src/time_step_stability.cpp
  src/equivalent_strain.cpp
  src/surface_correction.cpp
  src/wall_force.cpp
)
add_library(lbmlsm::solid ALIAS lbmlsm_solid)
target_include_directories(lbmlsm_solid PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# lbmlsm::coupling provides lbmlsm/common/check.hpp (LBMLSM_CHECK / LBMLSM_ASSERT).
target_link_libraries(lbmlsm_solid PUBLIC lbmlsm::coupling Eigen3::Eigen OpenMP::OpenMP_CXX)
# std::sqrt may set errno, which GCC treats as a side effect that blocks vectorising the spring
# force kernel; the library never reads errno. (Not -ffast-math: results stay IEEE-exact.)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(lbmlsm_solid PRIVATE -fno-math-errno)
endif()

# ---- solid_solver executable (process code: src/main.cpp) ----
# The process (app/): the only code where lbmlsm::solid meets the protocol library.
add_executable(solid_solver app/main.cpp app/solid_process.cpp app/solid_step_snapshot.cpp)
target_link_libraries(solid_solver PRIVATE lbmlsm::solid lbmlsm::coupling OpenMP::OpenMP_CXX)

# The first alternative solid participant: prescribed rigid motion, no springs (app/).
add_executable(prescribed_solid app/prescribed_solid.cpp)
target_link_libraries(prescribed_solid PRIVATE lbmlsm::solid lbmlsm::coupling)
# The motion law is a reference: clients/python/prescribed_solid.py computes the same formulas
# and the CI compares the exchanged arrays bit for bit. GCC contracts a*b + c into one fused
# multiply-add under -march=native (one rounding instead of two), which numpy never does; with
# contraction off both round every operation, on any machine and compiler.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(prescribed_solid PRIVATE -ffp-contract=off)
endif()
