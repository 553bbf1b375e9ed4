# fluid_fem: targets are added as the module grows
