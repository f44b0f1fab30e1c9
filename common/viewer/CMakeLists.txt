# pw::viewer (sequential frame renderer)
