"""Fig. 7 of the paper: the nominal run (λ = 0.8, with DO) in free and constrained motion.

    python examples/fig7.py out/fig7.png [--duration 10]

Five panels: (a) θd and the tip angle θt [deg], (b) contact force F_e and F_d = 20 N,
(c) coupling torque Γ_l [N·m], (d) sliding surface σ [deg/s], (e) applied voltage [V].
"""

from _common import parse, run, save

from flexarm.figures.runs import fig7

if __name__ == "__main__":
    args = parse(__doc__.splitlines()[0], ("output",))
    save(fig7(run("paper-08", args.duration)), args.output)
