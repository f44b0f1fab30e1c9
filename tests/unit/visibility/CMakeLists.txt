# unit tests of visibility
pw_add_test(visibility_test SOURCES visibility_test.cpp DEPS pw::visibility LABELS unit TIMEOUT 120)
