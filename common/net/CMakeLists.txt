# pw::net (see docs/architecture.md)
