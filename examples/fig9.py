"""Fig. 9 of the paper: convergence of the adaptive PID gains K_P, K_I, K_D (eq. 39).

    python examples/fig9.py out/fig9.png [--duration 10]
"""

from _common import parse, run, save

from flexarm.figures.runs import fig9

if __name__ == "__main__":
    args = parse(__doc__.splitlines()[0], ("output",))
    save(fig9(run("paper-08", args.duration)), args.output)
