slam:
  ba_window: 4
  ba_window: 5
