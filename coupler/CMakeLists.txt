# lbmlsm::analysis (Appendix B, frequency estimation) and the coupler process.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/analysis.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/analysis.cmake)
endif()

# The coupler process links only the shared protocol library and the analysis library:
# it never includes a solver.
if(TARGET lbmlsm_analysis)
  add_executable(coupler
    app/main.cpp
    app/co_simulation.cpp
    app/observables_recorder.cpp
    app/breathing_report.cpp
  )
  target_link_libraries(coupler PRIVATE lbmlsm::coupling lbmlsm::analysis)
endif()
