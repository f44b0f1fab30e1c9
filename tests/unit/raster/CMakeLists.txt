# Unit tests of common/raster; the comparison with the simulator's ray caster links acquisition.
pw_add_test(raster_test SOURCES raster_test.cpp DEPS pw::raster LABELS unit TIMEOUT 120)
pw_add_test(raster_raycast_test SOURCES raster_raycast_test.cpp
            DEPS pw::raster pw::prep_acquisition LABELS unit TIMEOUT 300)
