bedsim_add_tests(proto unit bedsim_wire)
