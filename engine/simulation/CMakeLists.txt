# ptsim_simulation: (being written)
