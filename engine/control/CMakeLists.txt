# ptsim_control: (being written)
