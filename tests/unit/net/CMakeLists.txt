# Unit tests of pw::net: message encoding, validation on receipt, the ZeroMQ transport on loopback.
pw_add_test(net_messages_test SOURCES net_messages_test.cpp DEPS pw::net LABELS unit TIMEOUT 60)
pw_add_test(net_transport_test SOURCES net_transport_test.cpp DEPS pw::net LABELS unit TIMEOUT 120)
