train:
  iterations: lots
slam:
  features: [1, 2]
node: 3
