renderer:
  x: 1
