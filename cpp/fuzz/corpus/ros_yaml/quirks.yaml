image: "m#1.pgm" # c
mode: Raw
resolution: 1_0.5e-1
origin: [ -1, 2.5, -0.0 ]
negate: no
 free_thresh: .1
