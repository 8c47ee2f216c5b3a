mapper:
  floor_tolerance: .nan
node:
  refine_iterations: -1e309
