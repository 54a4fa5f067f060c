# Engine modules, in dependency order.
add_subdirectory(math)
add_subdirectory(design)
add_subdirectory(plant)
add_subdirectory(control)
add_subdirectory(simulation)
add_subdirectory(scenario)
add_subdirectory(io)
add_subdirectory(cli)
