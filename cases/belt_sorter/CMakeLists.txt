sortflow_module(belt_sorter SOURCES belt_machine.cpp mass_flow_feed.cpp vibrating_feed.cpp sorter_sinks.cpp transport_metrics.cpp
                detection.cpp prediction.cpp valve_bar.cpp ejection.cpp sorting_metrics.cpp sorting.cpp
                physical_ejection.cpp
                belt_sorter_case.cpp DEPS sortflow_case_common sortflow_coupling)
