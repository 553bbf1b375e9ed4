# Benchmarks: bench_<name> executables printing a table and a final "RESULT name=..." line.
function(sortflow_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(bench_${name} ${B_SOURCES})
  target_link_libraries(bench_${name} PRIVATE ${B_DEPS})
endfunction()
sortflow_bench(point_location SOURCES bench_point_location.cpp DEPS sortflow_core)
