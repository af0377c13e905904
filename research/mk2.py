import sys; sys.path.insert(0, "docs/research")
from layouts import *
print(variant("sty_e5", sty_split(first=((5, 10),), start=5, ends=(6, 7, 8, 9))))
print(variant("sty_e6", sty_split(first=((6, 10),), start=6, ends=(7, 8, 9, 10))))
