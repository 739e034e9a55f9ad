# bench_solid: throughput of the lattice spring solver on the paper's shell (R = 50, h = 10).
add_executable(bench_solid bench_solid.cpp)
target_link_libraries(bench_solid PRIVATE lbmlsm::solid OpenMP::OpenMP_CXX)
