# real-data tests of io
