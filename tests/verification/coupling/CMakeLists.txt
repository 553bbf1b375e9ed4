# verification tests of coupling (closed forms and conservation)
sortflow_test(test_coupling_settling LABEL verification SOURCES test_settling.cpp DEPS sortflow_coupling TIMEOUT 600)
