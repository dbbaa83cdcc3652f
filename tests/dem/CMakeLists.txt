bedsim_add_tests(dem unit bedsim_dem)
