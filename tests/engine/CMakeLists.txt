bedsim_add_tests(engine unit bedsim_dem)
