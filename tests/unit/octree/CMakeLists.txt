# unit tests of octree
pw_add_test(octree_test SOURCES octree_test.cpp test_util.h DEPS pw::octree LABELS unit TIMEOUT 300)
pw_add_test(octree_crash_test SOURCES crash_test.cpp test_util.h DEPS pw::octree LABELS unit TIMEOUT 300)
add_dependencies(octree_crash_test pw-prep)
pw_add_test(octree_transforms_test SOURCES transforms_test.cpp DEPS pw::octree pw::prep_transforms LABELS unit)
add_dependencies(octree_transforms_test pw-prep)
pw_add_test(octree_spacing_test SOURCES spacing_test.cpp test_util.h DEPS pw::octree LABELS unit TIMEOUT 300)
pw_add_test(octree_tools_test SOURCES tools_test.cpp test_util.h DEPS pw::octree LABELS unit TIMEOUT 300)
add_dependencies(octree_tools_test pw-prep)
