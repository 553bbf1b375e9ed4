# system tests: case smoke runs (label system)
