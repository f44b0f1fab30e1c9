# pw::cache (see docs/architecture.md)
