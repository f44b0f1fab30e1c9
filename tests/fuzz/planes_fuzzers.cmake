# Fuzz target of preprocess/planes: the hybrid layer file (hybrid.bin).
# Corpus: tests/fuzz/corpus/fuzz_planes_layer (layers of small simulated models).
pw_add_fuzzer(fuzz_planes_layer SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/planes/layer_fuzzer.cpp
              DEPS pw::planes)
