pw_add_test(octree_realdata_test SOURCES octree_realdata_test.cpp DEPS pw::octree LABELS realdata TIMEOUT 300)
