# unit tests of cache
pw_add_test(cache_test SOURCES cache_test.cpp DEPS pw::cache LABELS unit TIMEOUT 120)
