# pw-server
