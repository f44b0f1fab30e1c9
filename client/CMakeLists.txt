# pw-client
