import sys; sys.path.insert(0, "docs/research")
from layouts import *
print(variant("sty5", sty_split()))
print(variant("sty5b", sty_split(first=((5, 10), (6, 10)))))
