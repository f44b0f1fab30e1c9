# Fuzz target of pw::net: the message decoder that every byte from the network goes through.
pw_add_fuzzer(fuzz_net_message SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/net/net_message_fuzzer.cpp
              DEPS pw::net)
# The CURVE secret key file parser (docs/formats/curve-secret.md).
pw_add_fuzzer(fuzz_net_curve_secret SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/net/curve_secret_fuzzer.cpp
              DEPS pw::net)
