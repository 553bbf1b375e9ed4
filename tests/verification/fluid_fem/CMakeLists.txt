# verification tests of fluid_fem
