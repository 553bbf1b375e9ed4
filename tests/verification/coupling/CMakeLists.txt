# verification tests of coupling (closed forms and conservation)
sortflow_test(test_coupling_settling LABEL verification SOURCES test_settling.cpp DEPS sortflow_coupling TIMEOUT 600)
sortflow_test(test_coupling_cluster_settling LABEL verification SOURCES test_cluster_settling.cpp DEPS sortflow_coupling TIMEOUT 600)
sortflow_test(test_coupling_conservation LABEL verification SOURCES test_conservation.cpp DEPS sortflow_coupling TIMEOUT 600)
sortflow_test(test_coupling_hindered_settling LABEL verification SOURCES test_hindered_settling.cpp DEPS sortflow_coupling TIMEOUT 600)
sortflow_test(test_coupling_packed_bed LABEL verification SOURCES test_packed_bed.cpp DEPS sortflow_coupling TIMEOUT 600)
# dense pile, 1 s at dt = 1 ms and 0.5 ms (3000 coupled steps): minutes, so label long, not verification
sortflow_test(test_coupling_pile_stability LABEL long SOURCES test_pile_stability.cpp DEPS sortflow_coupling TIMEOUT 1800)
sortflow_test(test_coupling_one_way_stream LABEL verification SOURCES test_one_way_stream.cpp DEPS sortflow_coupling TIMEOUT 600)
