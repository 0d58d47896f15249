%YAML 1.2
---
image: m.pgm
resolution: 1.0e-2
free_thresh: .1
...
