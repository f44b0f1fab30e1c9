# pw::visibility (see docs/architecture.md)
