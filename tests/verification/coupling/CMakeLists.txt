# verification tests of coupling
