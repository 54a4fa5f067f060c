# a scenario is a mapping, not a list
- plant
- T
