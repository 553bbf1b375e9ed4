add_subdirectory(jig)
