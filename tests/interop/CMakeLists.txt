# Interop tests: our exports opened by other software (docs/interop.md). Label: interop. They
# start child processes (pw-prep, pw-server, node, chromium) and install their npm packages into
# the build tree (tests/interop/npm_install.sh), never into the source tree.
pw_add_test(interop_potree_browser_test SOURCES potree_browser_test.cpp
            DEPS pw::io pw::image pw::core nlohmann_json::nlohmann_json LABELS interop TIMEOUT 600)
add_dependencies(interop_potree_browser_test pw-prep pw-server)
pw_add_test(interop_copc_test SOURCES copc_test.cpp
            DEPS pw::io pw::octree pw::core nlohmann_json::nlohmann_json LABELS interop TIMEOUT 600)
add_dependencies(interop_copc_test pw-prep)
