# The wire's transport benchmark (docs/performance.md, "Transport").
bedsim_add_bench(wire_bench bedsim_wire)
