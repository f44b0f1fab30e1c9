# The pump E57 sample (libE57 test data) against its PLY conversion.
pw_add_test(e57_pump_test SOURCES e57_pump_test.cpp DEPS pw::io LABELS realdata TIMEOUT 300)
