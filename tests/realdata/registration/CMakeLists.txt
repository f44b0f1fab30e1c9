# Real-data tests of preprocess/registration (../shared/data; each test skips when it is absent).
pw_add_test(registration_realdata_test SOURCES registration_realdata_test.cpp
            DEPS pw::prep_registration pw::io pw::image LABELS realdata TIMEOUT 900)
# FLANN (inside PCL's ICP) opens an OpenMP region per nearest-neighbour query; on a loaded
# machine the spinning worker threads make ICP many times slower. One thread is faster here.
set_tests_properties(registration_realdata_test PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
