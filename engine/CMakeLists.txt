# Engine modules, in dependency order.
add_subdirectory(math)
add_subdirectory(design)
add_subdirectory(io)
add_subdirectory(cli)
