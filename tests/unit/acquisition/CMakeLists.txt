# unit tests of acquisition
