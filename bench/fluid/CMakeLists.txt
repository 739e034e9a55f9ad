# bench_fluid: MLUPS of the fast D3Q19 kernel against a memory-bandwidth roofline measured in the
# same run (see bench_fluid.cpp --help).
add_executable(bench_fluid bench_fluid.cpp)
target_link_libraries(bench_fluid PRIVATE lbmlsm::fluid)
# bench_moments: one reading of the fluid's moments (observables, guards) at paper scale, against
# the per-node pass it replaced (see bench_moments.cpp --help).
add_executable(bench_moments bench_moments.cpp)
target_link_libraries(bench_moments PRIVATE lbmlsm::fluid)

# bench_mapping: Eqs. (13) and (16) of ShellCoupling, each MappingPath timed alternately in one
# process on the paper-scale shell (see bench_mapping.cpp --help).
# --limits times the very kernels (fluid_solver/src/mapping_group_kernels.hpp) on cache-resident
# bricks against the division throughput; like their own translation unit, without FMA contraction.
add_executable(bench_mapping bench_mapping.cpp mapping_limits.cpp)
target_link_libraries(bench_mapping PRIVATE lbmlsm::fluid)
target_include_directories(bench_mapping PRIVATE ${PROJECT_SOURCE_DIR}/fluid_solver/src)
set_source_files_properties(mapping_limits.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# bench_classify: the classification parts of ShellCoupling::prepare_step() (coverage, node
# creation/destruction, update_geometry, list maintenance) on the filled breathing shell at
# paper scale (see bench_classify.cpp --help).
add_executable(bench_classify bench_classify.cpp)
target_link_libraries(bench_classify PRIVATE lbmlsm::fluid)
