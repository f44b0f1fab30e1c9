# Unit tests of preprocess/planes (docs/algorithms.md section 7, docs/formats/hybrid.md).
pw_add_test(planes_test SOURCES planes_test.cpp DEPS pw::prep_planes pw::octree pw::image
            LABELS unit TIMEOUT 300)
