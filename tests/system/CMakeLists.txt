gaitd_add_subdirectories()
