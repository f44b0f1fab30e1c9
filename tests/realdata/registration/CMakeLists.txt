# real-data tests of registration
