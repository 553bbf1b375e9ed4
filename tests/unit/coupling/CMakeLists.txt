# unit tests of coupling
