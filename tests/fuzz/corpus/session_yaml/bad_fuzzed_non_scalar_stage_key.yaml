select:
  ? [a]
  : 1
