pw_add_test(image_test SOURCES image_test.cpp DEPS pw::image LABELS unit)
