# system tests: the command line and case smoke runs (label system)
add_test(NAME system_cli COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR})
set_tests_properties(system_cli PROPERTIES LABELS system TIMEOUT 600)
