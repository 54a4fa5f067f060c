# tests of engine/plant (being written)
