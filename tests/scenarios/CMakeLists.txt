# The plant library (scenarios/plant_*.yaml), one CTest entry per plant: `ptsim run` and `ptsim
# sweep` of the shipped file settle at T within the tolerance of plant_library_test.py, or, for
# the plants whose design fails today (scenarios/README.md, plant library), `ptsim run` exits 1
# with the documented message.
set(PTSIM_PYTHON /usr/bin/python3)
set(PLANTS_SETTLING double_integrator triple_integrator cart_pole spacecraft_attitude dc_motor stiff)
foreach(plant IN LISTS PLANTS_SETTLING)
  add_test(NAME scenario_plant_${plant}
           COMMAND ${PTSIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plant_library_test.py
                   --ptsim $<TARGET_FILE:ptsim> ${PROJECT_SOURCE_DIR}/scenarios/plant_${plant}.yaml)
  set_tests_properties(scenario_plant_${plant} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()
# Expected failure today (scenarios/README.md): the n = 10 chain's design misses the certificate
# (settling-rate error 2.1e-9 > 1e-9, cond P_T ~ 1e18).
add_test(NAME scenario_plant_integrator_chain_10
         COMMAND ${PTSIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plant_library_test.py
                 --ptsim $<TARGET_FILE:ptsim> ${PROJECT_SOURCE_DIR}/scenarios/plant_integrator_chain_10.yaml
                 --expect-failure "design: the computed design fails the certificate of Theorem 1")
# The fast-mode plant settles, with integration errors of t larger than the other plants': its
# loop turns at ~33 rad per T (PrescribedTimeDesign::rotation_rate, ~1e4 steps), and with the
# companion-run error estimate on (tests/simulation/homogeneous_coordinates_test.cpp) a run from a
# random x0 measured |t_s - T| = 4.3e-11 T with estimate 1.2e-10 T; the sweep's worst is 9.9e-10 T
# (4.96e-10 at T = 0.5, x0 up to 1e2), so 2000 rtol T leaves a factor 2.
add_test(NAME scenario_plant_fast_mode
         COMMAND ${PTSIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plant_library_test.py
                 --ptsim $<TARGET_FILE:ptsim> ${PROJECT_SOURCE_DIR}/scenarios/plant_fast_mode.yaml
                 --integration-rtols 2000)
set_tests_properties(scenario_plant_integrator_chain_10 scenario_plant_fast_mode
                     PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
