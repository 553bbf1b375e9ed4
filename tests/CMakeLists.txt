add_library(sortflow_test_main STATIC test_main.cpp)
target_link_libraries(sortflow_test_main PUBLIC Catch2::Catch2)

add_subdirectory(unit)
add_subdirectory(verification)
add_subdirectory(system)
