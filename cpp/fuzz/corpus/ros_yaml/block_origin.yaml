image: m.pgm
origin:
  - 1.5
  - -2.25
  - 0.0
resolution: 0.5
negate: on
mode: Scale
