base: &o [0.5, 0.25, 0.0]
image: "caf\u00e9 \"x\".pgm"
origin: *o
resolution: &r 0.125
spare: *r
