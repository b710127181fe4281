"""Integer kinds of the controllers compiled into the kernel (see control/compiled.py)."""

CTRL_HOLD = 0
CTRL_TICK = 1
CTRL_PD = 2
CTRL_APIDSMC = 3
