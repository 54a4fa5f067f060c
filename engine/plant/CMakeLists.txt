# ptsim_plant: the LTI plant x' = A x + B u + q2(t) and the exogenous signals q1, q2 (eq. system_q).
add_library(ptsim_plant signal.cpp lti_plant.cpp)
target_link_libraries(ptsim_plant PUBLIC ptsim_math)
ptsim_warnings(ptsim_plant)
