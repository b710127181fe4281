"""The scenario files flexarm ships, and the table of the paper's runs.

:data:`PAPER_RUNS` is the one table of the paper's nominal runs (Table III, Figs. 7–15): the
contact ratio λ → (scenario with the disturbance observer, scenario without it).
"""

PAPER_RUNS = {0.8: ("paper-08", "paper-08-no-do"), 0.7: ("paper-07", "paper-07-no-do")}
#: the headline scenario (the README's main job)
HEADLINE = "paper-08"
