import sys; sys.path.insert(0, "docs/research")
from layouts import *
print(variant("g5_sty_e5", chain(ggp_cols([1,2,3,4,5]), sty_split(first=((5, 10),), start=5, ends=(6, 7, 8, 9)))))
print(variant("g5_sty5", chain(ggp_cols([1,2,3,4,5]), sty_split())))
