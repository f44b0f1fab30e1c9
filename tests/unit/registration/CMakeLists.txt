# unit tests of registration
