# unit tests of octree
