bedsim_add_tests(coupling unit bedsim_dem)
