# pw::octree (see docs/architecture.md)
