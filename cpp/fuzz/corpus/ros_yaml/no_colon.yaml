image: m.pgm
resolution :0.05
