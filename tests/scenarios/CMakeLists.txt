# The plant library (scenarios/plant_*.yaml), one CTest entry per plant: `ptsim run` and `ptsim
# sweep` of the shipped file settle at T within the tolerance of plant_library_test.py, or, for
# the plants whose design fails today (scenarios/README.md, plant library), `ptsim run` exits 1
# with the documented message.
set(PTSIM_PYTHON /usr/bin/python3)
set(PLANTS_SETTLING double_integrator triple_integrator cart_pole spacecraft_attitude dc_motor stiff
    fast_mode integrator_chain_10)
foreach(plant IN LISTS PLANTS_SETTLING)
  add_test(NAME scenario_plant_${plant}
           COMMAND ${PTSIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plant_library_test.py
                   --ptsim $<TARGET_FILE:ptsim> ${PROJECT_SOURCE_DIR}/scenarios/plant_${plant}.yaml)
  set_tests_properties(scenario_plant_${plant} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()
set_tests_properties(scenario_plant_integrator_chain_10 PROPERTIES COST 6)  # 6 s, the others 0.3 s
