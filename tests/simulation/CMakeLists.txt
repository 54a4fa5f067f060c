# tests of engine/simulation (being written)
