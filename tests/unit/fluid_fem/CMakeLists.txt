# unit tests of fluid_fem
