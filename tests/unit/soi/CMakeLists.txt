# Unit tests of common/soi.
pw_add_test(soi_camera_test SOURCES omni_camera_test.cpp capture_test.cpp DEPS pw::soi LABELS unit TIMEOUT 120)
pw_add_test(soi_tree_test SOURCES tree_test.cpp DEPS pw::soi LABELS unit TIMEOUT 120)
pw_add_test(soi_coding_test SOURCES coding_test.cpp DEPS pw::soi LABELS unit TIMEOUT 120)
pw_add_test(soi_file_test SOURCES soi_file_test.cpp DEPS pw::soi LABELS unit TIMEOUT 120)
pw_add_test(soi_tools_test SOURCES soi_tools_test.cpp DEPS pw::soi nlohmann_json::nlohmann_json LABELS unit TIMEOUT 300)
add_dependencies(soi_tools_test pw-prep pw-server)
pw_add_test(soi_reconstruct_test SOURCES reconstruct_test.cpp DEPS pw::soi LABELS unit TIMEOUT 120)
pw_add_test(soi_cut_cache_test SOURCES cut_cache_test.cpp DEPS pw::soi LABELS unit TIMEOUT 120)
