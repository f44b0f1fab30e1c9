# unit tests of pw::export
pw_add_test(export_potree_test SOURCES potree_export_test.cpp potree_reader.h
            DEPS pw::export pw::octree nlohmann_json::nlohmann_json LABELS unit TIMEOUT 300)
