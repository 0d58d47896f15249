image: m.pgm
---
image: n.pgm
