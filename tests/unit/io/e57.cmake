# E57 reader/writer unit tests (synthetic files written by io/e57_writer).
pw_add_test(e57_test SOURCES e57_test.cpp e57_xml_test.cpp DEPS pw::io LABELS unit TIMEOUT 120)
