# bench_transit: the interface arrays' transit through the coupler, raw frames against shared
# memory, three processes over ipc without physics (see bench_transit.cpp --help).
add_executable(bench_transit bench_transit.cpp)
target_link_libraries(bench_transit PRIVATE lbmlsm::coupling)
