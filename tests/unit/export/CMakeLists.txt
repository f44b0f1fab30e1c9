# unit tests of pw::export
pw_add_test(export_potree_test SOURCES potree_export_test.cpp potree_reader.h
            DEPS pw::export pw::octree nlohmann_json::nlohmann_json LABELS unit TIMEOUT 300)
pw_add_test(export_copc_test SOURCES copc_export_test.cpp
            DEPS pw::export pw::octree pw::io LABELS unit TIMEOUT 300)
