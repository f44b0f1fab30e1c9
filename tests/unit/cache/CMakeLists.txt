# unit tests of cache
