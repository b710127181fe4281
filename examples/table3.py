"""Table III of the paper beside ours, as a bar chart (λ = 0.8 and 0.7, with and without DO).

    python examples/table3.py out/table3.png [--duration 10]

Prints the numbers too. With a --duration other than 10 s the numbers are not the paper's
criteria (eq. 54 normalises by t_f), only a smoke test.
"""

from _common import parse, run, save

from flexarm.analysis.metrics import paper_metrics
from flexarm.figures.table3 import table3_figure

if __name__ == "__main__":
    args = parse(__doc__.splitlines()[0], ("output",))
    runs = {}
    for lam, names in {0.8: ("paper-08", "paper-08-no-do"),
                       0.7: ("paper-07", "paper-07-no-do")}.items():
        for key, name in zip(("with_do", "without_do"), names, strict=True):
            r = run(name, args.duration)
            windows = (3.0, 4.5) if args.duration == 10.0 else (args.duration / 3,
                                                                 args.duration / 2)
            m = paper_metrics(r, t_c=windows[0], t_p=windows[1])
            runs[(lam, key)] = (None, r, m)
            print(f"λ = {lam:g} {key:<10}  e_p = {m.e_p_deg:.4f} deg  e_f = {m.e_f_N:.4f} N  "
                  f"RMSV = {m.rmsv_V:.4f} V")
    save(table3_figure(runs), args.output)
