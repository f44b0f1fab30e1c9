# unit tests of octree
pw_add_test(octree_test SOURCES octree_test.cpp test_util.h DEPS pw::octree LABELS unit TIMEOUT 300)
pw_add_test(octree_crash_test SOURCES crash_test.cpp test_util.h DEPS pw::octree LABELS unit TIMEOUT 300)
if(TARGET pw-prep)
  add_dependencies(octree_crash_test pw-prep)
endif()
