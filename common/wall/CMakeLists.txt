# pw::wall (see docs/architecture.md)
