# bench_solid: throughput of the lattice spring solver on the paper's shell (R = 50, h = 10).
add_executable(bench_solid bench_solid.cpp)
target_link_libraries(bench_solid PRIVATE lbmlsm::solid OpenMP::OpenMP_CXX)
# The bond-arithmetic limit loop must compile like the library's kernel (see solid_solver/):
# std::sqrt without errno, so that it vectorises.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(bench_solid PRIVATE -fno-math-errno)
endif()
# bench_solid_runs: the cost of the shell's short bond runs (shell vs full box, per spring).
add_executable(bench_solid_runs bench_solid_runs.cpp)
target_link_libraries(bench_solid_runs PRIVATE lbmlsm::solid OpenMP::OpenMP_CXX)
# bench_solid_node_centric: a prototype gather-free node-centric force kernel vs the sweep.
add_executable(bench_solid_node_centric bench_solid_node_centric.cpp)
target_link_libraries(bench_solid_node_centric PRIVATE lbmlsm::solid OpenMP::OpenMP_CXX)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(bench_solid_node_centric PRIVATE -fno-math-errno)
endif()
