# unit tests of contact_nscd
