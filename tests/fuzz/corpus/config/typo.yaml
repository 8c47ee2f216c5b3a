train:
  typo_key: 1
