session:
  ? {name: x}
  : 1
