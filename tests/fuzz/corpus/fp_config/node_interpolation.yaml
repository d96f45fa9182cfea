x: [1, {a: ${x.0}}]
model: ${x}
