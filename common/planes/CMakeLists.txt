# pw::planes: the hybrid layer of paper 001 beside a model (docs/formats/hybrid.md): its reader,
# writer and checks, and the 42-bit point and 448-bit quad codecs. The renderer reads it; the
# planes tool of preprocess/planes (RANSAC, atlases) writes it.
pw_add_library(planes SOURCES encoding.cpp encoding.h layer.cpp layer.h DEPS pw::core pw::octree)
