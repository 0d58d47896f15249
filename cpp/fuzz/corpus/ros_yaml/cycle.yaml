a: &a [*a, {k: *a}]
image: &i m.pgm
origin: *a
mode: *i
