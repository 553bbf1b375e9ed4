# verification tests of contact_nscd
