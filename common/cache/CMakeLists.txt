# pw::cache: LRU node cache bounded in bytes, fetch and prefetch threads, look-ahead prediction
# (paper 000 section 6; docs/architecture-viewer.md).
pw_add_library(cache
  SOURCES node_cache.cpp look_ahead.cpp node_cache.h look_ahead.h
  DEPS pw::core Threads::Threads)
