# lbmlsm::analysis (Appendix B, frequency estimation) and the coupler process.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/analysis.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/analysis.cmake)
endif()

# The coupling trace (--record) and its replay: coupler family, protocol library only.
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
add_library(lbmlsm_trace STATIC
  app/trace_format.cpp
  app/chunk_compressor.cpp
  app/trace_recorder.cpp
  app/trace_reader.cpp
  app/replay_comparison.cpp
  app/replay.cpp
)
target_include_directories(lbmlsm_trace PUBLIC app)
target_link_libraries(lbmlsm_trace PUBLIC lbmlsm::coupling PRIVATE ZLIB::ZLIB Threads::Threads)

# `replay`: drives ONE real participant with the recorded inputs of the other side and compares
# its replies with the recorded ones (scripts/lbmlsm replay).
add_executable(replay app/replay_main.cpp)
target_link_libraries(replay PRIVATE lbmlsm_trace)

# lbmlsm::acceleration: Aitken and IQN-ILS for the sub-iterations of implicit coupling
# (coupling.implicit; docs/protocol.md, "Sub-iterations").
add_library(lbmlsm_acceleration STATIC
  src/acceleration/interface_acceleration.cpp
  src/acceleration/aitken_acceleration.cpp
  src/acceleration/iqn_ils_acceleration.cpp
)
add_library(lbmlsm::acceleration ALIAS lbmlsm_acceleration)
target_include_directories(lbmlsm_acceleration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lbmlsm_acceleration PUBLIC lbmlsm::coupling)

# The coupler process links only the shared protocol library and the analysis library:
# it never includes a solver.
if(TARGET lbmlsm_analysis)
  add_executable(coupler
    app/main.cpp
    app/co_simulation.cpp
    app/co_simulation_checkpoint.cpp
    app/co_simulation_handshake.cpp
    app/co_simulation_implicit.cpp
    app/co_simulation_outputs.cpp
    app/co_simulation_step.cpp
    app/implicit_coupling_statistics.cpp
    app/observables_recorder.cpp
    app/breathing_report.cpp
  )
  target_link_libraries(coupler PRIVATE lbmlsm::coupling lbmlsm::analysis lbmlsm::acceleration lbmlsm_trace)
endif()
