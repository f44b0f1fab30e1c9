# Fuzz targets of pw::octree: the model metadata (model.json) and hierarchy parsers.
# Corpus: tests/fuzz/corpus/fuzz_octree_metadata and fuzz_octree_hierarchy (files of real models,
# format versions 1, 2 and 3).
pw_add_fuzzer(fuzz_octree_metadata SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/octree/metadata_fuzzer.cpp
              DEPS pw::octree)
pw_add_fuzzer(fuzz_octree_hierarchy SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/octree/hierarchy_fuzzer.cpp
              DEPS pw::octree)
