# hal_api: device contracts and plain data types (no OS headers, header only).
add_library(hal_api INTERFACE)
target_include_directories(hal_api INTERFACE include)

add_subdirectory(codec)
add_subdirectory(host)
add_subdirectory(linux)
