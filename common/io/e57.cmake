# E57 sources of pw::io (listed here so the E57 reader can grow on its own).
set(PW_IO_E57_SOURCES e57_reader.h e57_reader.cpp e57_writer.h e57_writer.cpp e57_pages.h
    e57_pages.cpp e57_xml.h e57_xml.cpp)
