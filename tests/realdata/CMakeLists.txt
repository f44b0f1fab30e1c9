add_subdirectory(io)
add_subdirectory(registration)
add_subdirectory(planes)
add_subdirectory(octree)
