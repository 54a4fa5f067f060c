# ptsim_plant: (being written)
