# tests of engine/scenario (being written)
