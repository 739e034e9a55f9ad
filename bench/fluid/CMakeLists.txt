# bench_fluid: MLUPS of the fast D3Q19 kernel against a memory-bandwidth roofline measured in the
# same run (see bench_fluid.cpp --help).
add_executable(bench_fluid bench_fluid.cpp)
target_link_libraries(bench_fluid PRIVATE lbmlsm::fluid)
