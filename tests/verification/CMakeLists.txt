# verification tests (label verification)
