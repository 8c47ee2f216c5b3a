train:
  init:
    knn: 100000000
