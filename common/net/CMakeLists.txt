# pw::net: the view/control/stats messages and the ZeroMQ transport (the only module that
# includes zmq.hpp).
find_package(cppzmq QUIET)
if(TARGET cppzmq)
  set(PW_ZMQ_TARGET cppzmq)
else()
  pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
  set(PW_ZMQ_TARGET PkgConfig::ZMQ)
endif()
pw_add_library(net SOURCES messages.cpp transport.cpp messages.h transport.h
               DEPS pw::core PRIVATE_DEPS ${PW_ZMQ_TARGET} Threads::Threads)
