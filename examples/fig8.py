"""Fig. 8 of the paper: the contact-point estimate λ̂ (Block III, eq. 24) against the true λ.

    python examples/fig8.py out/fig8.png [--duration 10]
"""

from _common import parse, run, save

from flexarm.figures.runs import fig8

if __name__ == "__main__":
    args = parse(__doc__.splitlines()[0], ("output",))
    save(fig8(run("paper-08", args.duration)), args.output)
