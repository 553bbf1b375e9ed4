# contact_nscd: targets are added as the module grows
