# system tests: the command line and case smoke runs (label system)
add_test(NAME system_cli COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR})
set_tests_properties(system_cli PROPERTIES LABELS system TIMEOUT 600)
# the same case and seed: identical results when repeated, on 1 or 2 threads, with --jobs 1 or 2
add_test(NAME system_determinism COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_determinism.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR})
set_tests_properties(system_determinism PROPERTIES LABELS system TIMEOUT 900
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
# mutated case files and meshes: exit 0 or 2 naming a key or file:line, never a crash or a hang
add_test(NAME system_fuzz_inputs COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_fuzz.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR} 40 1)
set_tests_properties(system_fuzz_inputs PROPERTIES LABELS system TIMEOUT 900)
add_test(NAME long_fuzz_inputs COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_fuzz.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR} 500 2)
set_tests_properties(long_fuzz_inputs PROPERTIES LABELS long TIMEOUT 7200)
# rigid clusters on a belt (grains runner, the real example case file, 250 steps)
add_test(NAME system_smoke_shapes_belt
         COMMAND $<TARGET_FILE:sortflow> run ${PROJECT_SOURCE_DIR}/cases/examples/shapes_belt.toml --smoke --quiet
                 --out ${CMAKE_CURRENT_BINARY_DIR}/smoke_shapes_belt)
set_tests_properties(system_smoke_shapes_belt PROPERTIES LABELS system TIMEOUT 600)
# fluid runner smoke runs: an axisymmetric pipe (uniform eddy viscosity), the round air jet
# of one nozzle (exit from the supply pressure, k-epsilon)
foreach(example pipe_axisymmetric nozzle_jet)
  add_test(NAME system_smoke_${example}
           COMMAND $<TARGET_FILE:sortflow> run ${PROJECT_SOURCE_DIR}/cases/examples/${example}.toml --smoke --quiet
                   --out ${CMAKE_CURRENT_BINARY_DIR}/smoke_${example})
  set_tests_properties(system_smoke_${example} PROPERTIES LABELS system TIMEOUT 600
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endforeach()
# coupled runner smoke runs (the real example case files, coarse mesh, 5 steps)
foreach(example sedimentation fluidised_bed)
  add_test(NAME system_smoke_${example}
           COMMAND $<TARGET_FILE:sortflow> run ${PROJECT_SOURCE_DIR}/cases/examples/${example}.toml --smoke --quiet
                   --out ${CMAKE_CURRENT_BINARY_DIR}/smoke_${example})
  set_tests_properties(system_smoke_${example} PROPERTIES LABELS system TIMEOUT 600
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endforeach()
add_test(NAME system_jig_smoke COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_jig.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR} smoke)
set_tests_properties(system_jig_smoke PROPERTIES LABELS system TIMEOUT 900)
# the jig with rigid clusters (cases/examples/jig_shapes.toml): pile, cache, metrics
add_test(NAME system_jig_shapes COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_jig.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR} shapes)
set_tests_properties(system_jig_shapes PROPERTIES LABELS system TIMEOUT 900)
add_test(NAME system_jig_sweep COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_jig.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR} sweep)
set_tests_properties(system_jig_sweep PROPERTIES LABELS system TIMEOUT 900)
# long validation, opt-in: ctest -L long
add_test(NAME long_jig_quarter_sorts COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_jig_quarter.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR})
set_tests_properties(long_jig_quarter_sorts PROPERTIES LABELS long TIMEOUT 14400)
# dry grains runner smoke runs (the real example case files) with physical checks
foreach(example pile belt)
  add_test(NAME system_grains_${example}
           COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_grains.py $<TARGET_FILE:sortflow>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/smoke_grains_${example} ${example})
  set_tests_properties(system_grains_${example} PROPERTIES LABELS system TIMEOUT 600)
endforeach()
# the dry sorter-like smoke case (issue 18): a coarse nozzle_jet field exported with its nozzle
# frame, grains falling across it deflected within a factor of the straight-path impulse
add_test(NAME system_jet_deflection COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_jet_deflection.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/jet_deflection)
set_tests_properties(system_jet_deflection PROPERTIES LABELS system TIMEOUT 600
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
# granular column collapse released by lifting a finite gate (cases/examples/gate_column.toml):
# two aspect ratios, the run-out reported against the literature's scaling
add_test(NAME system_gate_column
         COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_gate_column.py $<TARGET_FILE:sortflow>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/gate_column)
set_tests_properties(system_gate_column PROPERTIES LABELS system TIMEOUT 900)
# the belt sorter: its demo in full (files, mass ledger, feed rate, belt speed at the head end,
# bins, plots), a belt-speed sweep, and bad input refused with key and line
foreach(what demo sweep vibrating bad physical)
  add_test(NAME system_belt_sorter_${what}
           COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_belt_sorter.py $<TARGET_FILE:sortflow>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/belt_sorter_${what} ${what})
  set_tests_properties(system_belt_sorter_${what} PROPERTIES LABELS system TIMEOUT 600)
endforeach()
# checkpoints and restarts (docs/RESTART.md): a restart from the middle checkpoint gives every
# output of the uninterrupted run bit for bit, per runner; refusals; a jig killed with SIGKILL
foreach(what grains shapes coupled fluid k_epsilon jig belt_sorter belt_sorter_vibrating refuse kill sweep)
  add_test(NAME system_restart_${what} COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_restart.py
           $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR} ${what})
  set_tests_properties(system_restart_${what} PROPERTIES LABELS system TIMEOUT 900
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endforeach()
# The kill test (17 SIGKILLs, half of them inside an output write, about 3 minutes) is opt-in
# (label long) for its length. It once found fluid.h5's metadata damaged for a listed step when the
# series appended to one file; each step is its own file now (core/step_files.h).
set_tests_properties(system_restart_kill PROPERTIES LABELS "system;long")
