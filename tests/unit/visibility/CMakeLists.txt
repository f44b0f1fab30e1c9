# unit tests of visibility
pw_add_test(visibility_test SOURCES visibility_test.cpp DEPS pw::visibility LABELS unit TIMEOUT 120)
# cPLP's adaptive depth splats against the cpu backend's pixels.
pw_add_test(visibility_splat_test SOURCES splat_test.cpp
            DEPS pw::visibility pw::render pw::octree LABELS unit TIMEOUT 60)
