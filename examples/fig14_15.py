"""Figs. 14 and 15 of the paper: APIDSMC with DO (black) against without DO (red), λ = 0.8.

    python examples/fig14_15.py out/fig14.png [out/fig15.png] [--duration 10]

Fig. 14 has fig7's panels for both runs, Fig. 15 the adaptive gains. Without the second
path Fig. 15 is saved beside the first as fig15.png. This is the headline comparison.
"""

from _common import parse, run, save

from flexarm.figures.runs import fig14, fig15

if __name__ == "__main__":
    args = parse(__doc__.splitlines()[0], ("output", "output15"))
    with_do, without_do = run("paper-08", args.duration), run("paper-08-no-do", args.duration)
    save(fig14(with_do, without_do), args.output)
    save(fig15(with_do, without_do), args.output15 or args.output.with_name("fig15.png"))
