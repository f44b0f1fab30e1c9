# pw::render (see docs/architecture.md)
