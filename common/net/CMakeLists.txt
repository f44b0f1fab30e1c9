# pw::net: the view/control/stats messages and the ZeroMQ transport (the only module that
# includes zmq.hpp).
find_package(cppzmq REQUIRED)
pw_add_library(net SOURCES messages.cpp transport.cpp messages.h transport.h
               DEPS pw::core PRIVATE_DEPS cppzmq Threads::Threads)
