# Real-data tests of preprocess/registration (../shared/data; each test skips when it is absent).
pw_add_test(registration_realdata_test SOURCES registration_realdata_test.cpp
            DEPS pw::prep_registration pw::io pw::image LABELS realdata TIMEOUT 900)
