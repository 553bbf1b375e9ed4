# unit tests of the belt sorter's pieces: the mass-flow feed, the machine's places, the metrics
sortflow_test(test_belt_sorter LABEL unit SOURCES test_mass_flow_feed.cpp test_transport_metrics.cpp
              test_sorting.cpp
              DEPS sortflow_belt_sorter sortflow_coupling)
