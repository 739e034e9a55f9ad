# Benchmarks: executables that report figures; never timed assertions (see docs/performance.md).
foreach(component solid fluid transit)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
