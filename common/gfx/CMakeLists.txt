# pw::gfx (see docs/architecture.md)
