add_subdirectory(core)
add_subdirectory(fluid_fem)
add_subdirectory(contact_nscd)
add_subdirectory(coupling)
