add_executable(sortflow main.cpp commands.cpp sweep.cpp registration.cpp)
target_link_libraries(sortflow PRIVATE sortflow_core sortflow_case_fluid sortflow_case_grains sortflow_case_coupled
  sortflow_jig sortflow_belt_sorter CLI11::CLI11)
set_target_properties(sortflow PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
