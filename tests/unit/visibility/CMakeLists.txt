# unit tests of visibility
