model:
  a: ${.b}
  b: ${..model.a}
