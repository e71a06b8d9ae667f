add_subdirectory(control)
add_subdirectory(platform)
add_subdirectory(hal)
add_subdirectory(analysis)
