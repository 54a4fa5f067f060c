# tests of engine/control (being written)
