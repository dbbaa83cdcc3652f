bedsim_add_tests(heat unit bedsim_dem)
