image: m.pgm
negate: 1
mode: raw
