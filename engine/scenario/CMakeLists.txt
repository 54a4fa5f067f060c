# ptsim_scenario: (being written)
