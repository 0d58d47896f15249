image: m.pgm
? [complex, key]
: value
meta: {by: x, tags: [a, b], n: {k: 1}}
image2: |-
  literal
image3: >-
  folded
  text
